"""The population loop (``algo=es``): ask -> batched rollouts -> tell, one generation at a time.

It shares with the off-policy loop the run folder, ``metrics.csv`` (``frames`` is the env
frames the population consumed, so ES and SAC curves share an x-axis), the loggers, the
progress bar, checkpoints (``ckpt/last.pt`` every ``ckpt_every`` frames, at the end and on
Ctrl-C/SIGTERM; ``ckpt/best.pt`` at the best evaluation) and the deterministic evaluation
(``sacrl.evaluation.Evaluator`` on a TorchRL env from ``make_env``, after the generation
that crosses a multiple of ``eval.every`` frames). A generation's seeds follow from
``(seed, generation)``, so a resumed run continues the same sequence of generations.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig

from sacrl import checkpoint as ckpt
from sacrl.envs import make_env, plain
from sacrl.evaluation import Evaluator
from sacrl.loops.common import Counters, crossed, save_checkpoint
from sacrl.loops.evolution.population import Result, make_pool
from sacrl.rundir import EVAL_SEED_OFFSET, eval_render_size, fit_state, init_from, prepare_run

log = logging.getLogger("sacrl")


@dataclass
class ESSchedule:
    total_frames: int
    eval_every: int  # frames, 0 = never
    ckpt_every: int  # frames


class EvolutionLoop:
    def __init__(self, schedule: ESSchedule, algo, pool, evaluator: Evaluator, sink, ckpt_dir):
        self.s, self.algo, self.pool, self.evaluator = schedule, algo, pool, evaluator
        self.sink = sink  # .row(dict), .progress(frames, eval), as in the off-policy loop
        self.ckpt_dir = Path(ckpt_dir)
        self.counters = Counters()
        self.stop_requested = lambda: False

    def run(self) -> str:
        """Generations until the budget is spent ("done") or a stop is requested."""
        if self.counters.frames >= self.s.total_frames:
            return "done"
        start = time.perf_counter() - self.counters.wall_s
        while True:
            before = self.counters.frames
            stats, result = self._generation()
            self.counters.wall_s = time.perf_counter() - start
            last = self.counters.frames >= self.s.total_frames
            self._hooks(before, stats, result)
            if last or self.stop_requested():
                self.save(ckpt.LAST)
                return "done" if last else "interrupted"

    def _generation(self) -> tuple[dict, Result]:
        gen = self.algo.ask()
        result = self.pool.evaluate(gen)
        # Member order throughout, so every backend and worker count gives the same sums.
        count = int(result.lengths.sum())
        stats = self.algo.tell(
            gen, result.returns, result.obs_sum.sum(0), result.obs_sumsq.sum(0), count
        )
        self.counters.frames += count
        self.counters.episodes += gen.size
        self.counters.updates += 1
        return stats, result

    def _hooks(self, before: int, stats: dict, result: Result) -> None:
        # after the generation that crosses a multiple of eval_every (not at the end: N +
        # resume + M generations must log what N + M does)
        do_eval = crossed(self.s.eval_every, before, self.counters.frames)
        row = self._row(stats, result, do_eval)
        self.sink.progress(self.counters.frames - before, row.get("eval/return_mean"))
        if crossed(self.s.ckpt_every, before, self.counters.frames):
            self.save(ckpt.LAST)

    def _row(self, stats: dict, result: Result, do_eval: bool) -> dict:
        row = {**asdict(self.counters), "generation": self.counters.updates}
        row.update({f"train/{k}": v for k, v in stats.items()})
        row["train/episode_return"] = stats["fitness_mean"]
        row["train/episode_length"] = float(result.lengths.mean())
        for key, values in result.infos.items():
            if (values == values).any():  # not all NaN
                row[f"train/{key}"] = float(values[values == values].mean())
        if do_eval:  # the mean policy: no noise, frozen observation statistics
            row.update(self.evaluator(self.algo, self.counters))
        self.sink.row(row)
        return row

    def state_dict(self) -> dict:
        return {
            "algo": self.algo.state_dict(),
            "counters": asdict(self.counters),
            "best_return": self.evaluator.best_return,
            "rng": ckpt.rng_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.algo.load_state_dict(state["algo"])
        self.counters = Counters.restore(state["counters"])
        self.evaluator.best_return = state["best_return"]
        ckpt.set_rng_state(state["rng"])

    def save(self, name: str) -> None:
        save_checkpoint(self.state_dict(), self.sink, self.ckpt_dir / name, self.counters.frames)

    def close(self) -> None:
        self.pool.close()
        self.evaluator.close()


def resolve_workers(algo_cfg) -> int:
    """``algo.workers``, or null: one per core, at most one per member."""
    return int(algo_cfg.get("workers") or min(os.cpu_count() or 1, int(algo_cfg.population)))


def build_loop(cfg: DictConfig, run_dir: Path, sink) -> EvolutionLoop:
    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    eval_env = make_env(cfg.env, seed=eval_seed, device="cpu", render_size=eval_render_size(cfg))
    algo = instantiate(cfg.algo, _convert_="all")(eval_env, device="cpu")
    a = cfg.algo
    env_cfg = plain(cfg.env)
    pool = make_pool(
        env_cfg, algo.spec, a.backend, resolve_workers(a), a.lockstep_members, a.get("ray_address")
    )
    schedule = ESSchedule(
        total_frames=cfg.total_frames,
        eval_every=int(cfg.eval.every),
        ckpt_every=cfg.ckpt_every,
    )
    info_keys = env_cfg.get("info_keys") or {}
    evaluator = Evaluator(eval_env, cfg.eval.episodes, eval_seed, info_keys, run_dir / "ckpt", sink)
    return EvolutionLoop(schedule, algo, pool, evaluator, sink, run_dir / "ckpt")


@contextmanager
def opened_run(cfg: DictConfig, run_dir: str | Path) -> Iterator[EvolutionLoop]:
    """The loop of ``run_dir`` (new, or resumed from its
    checkpoint), ready to ``run()``; its workers and metrics file are closed on exit."""
    run_dir, state, sink = prepare_run(cfg, run_dir)
    try:
        loop = build_loop(cfg, run_dir, sink)
        try:
            if state is not None:
                fit_state(loop.load_state_dict, state, f"{run_dir / 'ckpt'}'s checkpoint")
                log.info("resumed %s at frame %d", run_dir, loop.counters.frames)
            elif cfg.get("init_from"):
                log.info("parameters from %s", init_from(loop.algo, cfg.init_from))
            yield loop
        finally:
            loop.close()
    finally:
        sink.close()
