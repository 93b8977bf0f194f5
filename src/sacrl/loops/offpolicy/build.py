"""The off-policy loop of a run folder, built from its validated config: K >= 1 lanes, each
resumed from its checkpoint or, when it has none, started from ``init_from``."""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from sacrl import fits
from sacrl import status as run_status
from sacrl.envs import make_env, make_train_env
from sacrl.errors import ConfigError, FolderInUse
from sacrl.evaluation import Evaluator
from sacrl.loops.offpolicy.collect import make_collector
from sacrl.loops.offpolicy.loop import Lane, OffPolicyLoop, Schedule
from sacrl.loops.offpolicy.seeds import (
    MARKER,
    NO_STREAM,
    SeedStream,
    group_seeds,
    seed_config,
    seed_factory,
)
from sacrl.resuming import record_resume, resume_changes
from sacrl.rundir import (
    EVAL_SEED_OFFSET,
    eval_render_size,
    fit_state,
    held,
    init_from,
    prepare_run,
    set_threads,
)
from sacrl.schedules import make_switches, start_config
from sacrl.version import stamp

log = logging.getLogger("sacrl")


def make_schedule(cfg: DictConfig) -> Schedule:
    return Schedule(
        total_frames=cfg.total_frames,
        init_random_frames=cfg.offpolicy.init_random_frames,
        frames_per_batch=cfg.offpolicy.frames_per_batch,
        utd_ratio=cfg.offpolicy.utd_ratio,
        batch_size=cfg.offpolicy.batch_size,
        log_every=cfg.offpolicy.log_every,
        eval_every=cfg.eval.every,
        ckpt_every=cfg.ckpt_every,
        info_keys=dict(cfg.env.get("info_keys") or {}),
    )


def make_buffer(cfg: DictConfig, device) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.offpolicy.buffer_size, device=device)
    )


def check_fits(cfg: DictConfig, env) -> None:
    """Sizes this machine cannot hold are refused before they are allocated (``sacrl.fits``):
    the replay buffer (a transition as the env's own fake step sizes it) and the networks."""
    if "observation" in env.observation_spec.keys() and cfg.algo.get("hidden_sizes"):
        obs, act = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
        fits.check_networks(cfg.algo.hidden_sizes, int(obs), int(act))
    fits.check_buffer(int(cfg.offpolicy.buffer_size), int(env.fake_tensordict().bytes()))


def build_lane(
    cfg: DictConfig, run_dir: Path, sink, frames_done=0, algo_factory=None, stream=NO_STREAM
) -> Lane:
    """One seed's lane; ``algo_factory(env, device)`` builds its algorithm (by default from
    ``cfg.algo``; a seed group passes its seeds' views)."""
    device = torch.device(cfg.runtime.device)
    env_cfg = start_config(cfg.env)  # every leg working until a scheduled switch
    train_env = make_train_env(env_cfg, seed=cfg.seed, workers=cfg.runtime.env_workers)
    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    schedule = make_schedule(cfg)
    eval_env = make_env(env_cfg, seed=eval_seed, device="cpu", render_size=eval_render_size(cfg))
    check_fits(cfg, eval_env)
    # Shapes from the unbatched eval env: a ParallelEnv's specs lead with the worker dim.
    algo = (algo_factory or seed_factory(cfg, 0, 1, {}))(eval_env, device=device)
    helper = cfg.runtime.eval_helper if cfg.eval.every else False
    evaluator = Evaluator(eval_env, cfg.eval.episodes, eval_seed, schedule.info_keys,
                          run_dir / "ckpt", sink, helper)  # fmt: skip
    return Lane(
        schedule,
        algo,
        make_collector(cfg, train_env, algo.policy, device, frames_done),
        make_buffer(cfg, "cpu"),
        train_env,
        evaluator,
        sink,
        run_dir,
        switches=make_switches(cfg.env, [train_env, evaluator.env]),
        stream=stream,
    )


def start_lane(cfg, run_dir, sink, state, algo_factory=None, stream=NO_STREAM) -> Lane:
    """The lane, resumed from ``state`` (a checkpoint of its folder) or, when there is none,
    started from ``cfg.init_from``'s networks: resume wins."""
    frames_done = state["counters"]["frames"] if state else 0
    lane = build_lane(cfg, run_dir, sink, frames_done, algo_factory, stream)
    try:
        if state is not None:
            fit_state(lane.load_state_dict, state, f"{run_dir / 'ckpt'}'s checkpoint")
            log.info("resumed %s at frame %d", run_dir, frames_done)
        elif cfg.get("init_from"):
            log.info("networks from %s", init_from(lane.algo, cfg.init_from))
    except BaseException:
        lane.collector.shutdown()
        lane.evaluator.close()
        raise
    return lane


def lane_folders(cfg: DictConfig, run_dir: Path) -> tuple[list[Path], list[DictConfig], list]:
    """Folders, configs and RNG streams of the K seeds: the run's own folder for K = 1; for
    K > 1 ``seed<s>/`` inside it, each with the config of a lone run of that seed."""
    seeds = group_seeds(cfg)
    if len(seeds) == 1:
        return [run_dir], [cfg], [NO_STREAM]
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.yaml").exists():
        stamp(run_dir)
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    folders = [run_dir / f"seed{s}" for s in seeds]
    marker = {"seeds": seeds, "folders": [d.name for d in folders]}
    (run_dir / MARKER).write_text(json.dumps(marker))
    set_threads(cfg.runtime.threads)
    configs = [seed_config(cfg, s, first=k == 0) for k, s in enumerate(seeds)]
    return folders, configs, [SeedStream() for _ in seeds]


def hold_seed_folders(folders: list[Path], configs: list[DictConfig], stack: ExitStack) -> dict:
    """A group's seed folders, each held by this process (a lone ``resume=`` of one waits
    its turn), and each one's resumable changes (checked, not yet written)."""
    for folder in folders:  # every lock before any write
        stack.enter_context(held(folder))
    return {folder: resume_changes(folder, one)
            for folder, one in zip(folders, configs, strict=True)
            if (folder / "config.yaml").exists()}  # fmt: skip


def mark_seeds_running(lanes: list[Lane], configs: list[DictConfig], changes: dict) -> None:
    """Once every seed's lane is built: each config.yaml what the seed now runs (a group
    resume's changes, recorded in its resumes.jsonl too), each status running."""
    seeds = [int(one.seed) for one in configs]
    for lane, one in zip(lanes, configs, strict=True):
        if changes.get(lane.run_dir):
            record_resume(lane.run_dir, one, changes[lane.run_dir], lane.counters.frames)
        run_status.write(lane.run_dir, "running", total_frames=int(one.total_frames),
                         group=seeds)  # fmt: skip


@contextmanager
def seed_named(folder: Path, k_seeds: int) -> Iterator[None]:
    """A seed's folder refused while a group opens: the line says which seed, that nothing
    changed, and how to go on."""
    try:
        yield
    except ConfigError as err:
        if k_seeds == 1 or isinstance(err, FolderInUse):
            raise
        raise ConfigError(
            f"{err} (seed folder {folder.name} of the group; nothing was changed: repair it, "
            "or move it away to start that seed over, and resume the group again)"
        ) from None


@contextmanager
def opened_run(cfg: DictConfig, run_dir: str | Path) -> Iterator[OffPolicyLoop]:
    """The loop of ``run_dir`` (new, or resumed from its checkpoints), ready to ``run()``;
    every lane's envs (worker processes too) and metrics file are closed on exit, and with
    K > 1 a failure is recorded in every seed's ``status.json``."""
    folders, configs, streams = lane_folders(cfg, Path(run_dir))
    k_seeds = len(folders)
    holder: dict = {}  # the stacked group, made with the first seed's lane
    lanes, sinks = [], []
    locks = ExitStack()
    try:
        changes = hold_seed_folders(folders, configs, locks) if k_seeds > 1 else {}
        for k, (folder, one, stream) in enumerate(zip(folders, configs, streams, strict=True)):
            with stream.active(), seed_named(folder, k_seeds):  # prepare_run seeds the stream
                folder, state, sink = prepare_run(one, folder)
                sinks.append(sink)
                factory = seed_factory(one, k, k_seeds, holder)
                lanes.append(start_lane(one, folder, sink, state, factory, stream))
        if k_seeds > 1:
            mark_seeds_running(lanes, configs, changes)
        yield OffPolicyLoop(lanes, holder["group"])
    except ConfigError:
        raise  # refused (another process holds a seed, a seed's folder disagrees with its
        # checkpoint) before any seed's folder changed: every status stays as it was
    except BaseException as err:
        for folder in folders if k_seeds > 1 else []:
            run_status.write_failure(folder, err)
        raise
    finally:
        for lane in lanes:
            lane.collector.shutdown()
            lane.evaluator.close()
        for sink in sinks:
            sink.close()
        locks.close()
