"""``python -m sacrl.convert RUN_DIR [RUN_DIR ...]``: a run folder that sacrl 0.1 wrote with
``algo.impl=torchrl`` (SAC, TD3 or SAC-V on a TorchRL loss) made into one of the TorchRL
adapter (``algo=torchrl_<algo>``): its config's algo node and the algo state of each of its
checkpoints. Then it resumes, loads in ``sacrl.evaluate`` and serves as ``init_from``. A
seed group's folder converts with its seeds' folders. The originals stay beside the new files
(``*.sacrl-0.1``). Folders of the default (fused) implementation need nothing: they resume
as they are.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from sacrl import checkpoint as ckpt
from sacrl.app import config_dir
from sacrl.errors import ConfigError

OLD = {"make_sac": "sac", "make_td3": "td3", "make_sac_v": "sac_v"}
BACKUP = ".sacrl-0.1"
TANH_BOUNDS = ("action_low", "action_high")


def algo_name(algo: DictConfig) -> str | None:
    """sac, td3 or sac_v for a sacrl 0.1 TorchRL algo node; None for anything else."""
    factory = str(algo.get("_target_", "")).rsplit(".", 1)[-1]
    return OLD.get(factory) if algo.get("impl") == "torchrl" else None


def converted_algo(old: DictConfig, half_range: float | None) -> DictConfig:
    """The adapter's algo node with the old node's settings (``half_range``: TD3's noise
    scale, sacrl 0.1's noises being fractions of it, TD3Loss's in action units)."""
    name = algo_name(old)
    new = OmegaConf.load(Path(config_dir()) / "algo" / f"torchrl_{name}.yaml")
    own = [k for k in ("actor_lr", "critic_lr", "alpha_lr", "value_lr") if old.get(k)]
    if any(old[k] != old.lr for k in own):
        raise ConfigError(f"convert: the adapter has one lr; this run sets {own} apart")
    for key in ("hidden_sizes", "lr", "gamma", "tau"):
        new[key] = old[key]
    moves = {
        "sac": {"alpha_init": "loss.alpha_init", "target_entropy": "loss.target_entropy"},
        "td3": {"policy_delay": "policy_delay", "exploration_noise": "exploration.sigma",
                "max_val": "networks.actor_network.max_val"},
        "sac_v": {"alpha": "loss.alpha", "reward_scale": "loss.reward_scale",
                  "actor_q": "loss.actor_q"},
    }[name]  # fmt: skip
    for key, dotted in moves.items():
        OmegaConf.update(new, dotted, old[key])
    if name == "sac":
        new.loss.fixed_alpha = not old.learn_alpha
    if name == "td3":
        new.loss.policy_noise = float(old.policy_noise) * half_range
        new.loss.noise_clip = float(old.noise_clip) * half_range
    return new


def converted_state(old: dict, updates: int) -> dict:
    """sacrl 0.1's TorchRL algo state in the adapter's format (TD3's two optimisers become
    one with a param group each: the actor's, then the critics')."""
    if "actor_optimizer" not in old:
        return {"loss": old["loss"], "optimizer": old["optimizer"], "updates": updates, "last": {}}
    actor, critic = old["actor_optimizer"], old["critic_optimizer"]
    # sacrl 0.1 gave the actor's optimiser the actor's TanhModule bounds too (buffers,
    # never stepped); the adapter gives Adam trained parameters only.
    names = [k for k in old["loss"] if k.startswith("actor_network_params.")]
    own = actor["param_groups"][0]["params"]
    kept = [i for i, n in zip(own, names, strict=True) if not n.endswith(TANH_BOUNDS)]
    at = {i: j for j, i in enumerate(kept)}  # each optimiser numbers its own from 0
    at_critic = {i: len(kept) + j for j, i in enumerate(critic["param_groups"][0]["params"])}
    groups = [dict(actor["param_groups"][0]), dict(critic["param_groups"][0])]
    groups[0]["params"], groups[1]["params"] = list(at.values()), list(at_critic.values())
    state = {at[i]: s for i, s in actor["state"].items()}
    state.update({at_critic[i]: s for i, s in critic["state"].items()})
    return {
        "loss": old["loss"],
        "optimizer": {"state": state, "param_groups": groups},
        "updates": int(old["updates"]),
        "last": {"loss_actor": old["last_actor_loss"]},
    }


def half_range_of(cfg: DictConfig) -> float:
    """The half range of the env's actions, one number for every dimension."""
    from sacrl.envs import make_env

    space = make_env(cfg.env, seed=0).action_spec.space
    half = ((space.high - space.low) / 2).double()
    if not bool((half == half[0]).all()):
        raise ConfigError("convert: TD3Loss takes one noise scale; this env's ranges differ")
    return float(half[0])


def convert_folder(run_dir: Path) -> list[Path]:
    """Convert ``run_dir`` (and its seeds' folders); the files it rewrote."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    if algo_name(cfg.algo) is None:
        return []
    half = half_range_of(cfg) if algo_name(cfg.algo) == "td3" else None
    new = cfg.copy()
    new.algo = converted_algo(cfg.algo, half)  # the node whole, none of the old keys
    written = [_replace(run_dir / "config.yaml", lambda p: OmegaConf.save(new, p))]
    for path in sorted((run_dir / "ckpt").glob("*.pt")):
        state = ckpt.load(path)
        counters = state.get("counters", state)
        state["algo"] = converted_state(state["algo"], int(counters.get("updates", 0)))
        written.append(_replace(path, lambda p, s=state: ckpt.save_atomic(s, p)))
    for seed_dir in sorted(p for p in run_dir.glob("seed*") if (p / "config.yaml").exists()):
        written += convert_folder(seed_dir)
    return written


def _replace(path: Path, write) -> Path:
    shutil.copy2(path, path.with_name(path.name + BACKUP))
    write(path)
    return path


def main(argv: list[str] | None = None) -> int:
    folders = [Path(a) for a in (sys.argv[1:] if argv is None else argv)]
    if not folders:
        print(__doc__.strip().splitlines()[0])
        return 2
    for folder in folders:
        try:
            written = convert_folder(folder)
        except (ConfigError, FileNotFoundError) as err:
            print(f"{folder}: {err}", file=sys.stderr)
            return 2
        done = f"converted ({len(written)} files)" if written else "nothing to convert"
        print(f"{folder}: {done}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
