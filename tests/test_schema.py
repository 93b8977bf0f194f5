"""The config schema: each bad value of the fault pass is one line naming the key, the value
and what is allowed; an unknown key gets "did you mean"; the schema agrees with the code it
guards (constructor arguments, registered episode limits); and ``python -m sacrl`` refuses a
bad value before torch is imported, leaving no folder."""

from __future__ import annotations

import inspect

import gymnasium as gym
import pytest
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv
from hydra.utils import get_object

import sacrl.envs  # noqa: F401  (registers the sacrl/ ids)
from sacrl.errors import ConfigError
from sacrl.schema import algos as algo_schema
from sacrl.schema import envs as env_schema
from sacrl.schema import validate
from tests.conftest import make_cfg
from tests.helpers import ALGOS, sacrl

# (overrides, the start of the one line). Each was a traceback, accepted, or misleading before.
BAD = [
    (["seed=-1"], "seed=-1 is invalid: it must be >= 0"),
    (["algo.hidden_sizes=[0]"], "algo.hidden_sizes=[0] is invalid: entry 0: it must be >= 1"),
    (["algo.hidden_sizes=[-5]"], "algo.hidden_sizes=[-5] is invalid: entry 0"),
    (["algo.hidden_sizes=[64,0]"], "algo.hidden_sizes=[64, 0] is invalid: entry 1"),
    (["algo.hidden_sizes=abc"], "algo.hidden_sizes='abc' is invalid: it must be a list"),
    (
        ["algo.hidden_sizes=[32.5]"],
        "algo.hidden_sizes=[32.5] is invalid: entry 0: it must be an integer",
    ),
    (["runtime.threads=-1"], "runtime.threads=-1 is invalid: it must be >= 1"),
    (["runtime.threads=abc"], "runtime.threads='abc' is invalid: it must be an integer"),
    (["runtime.threads=0"], "runtime.threads=0 is invalid: it must be >= 1"),
    (["eval.episodes=1.5"], "eval.episodes=1.5 is invalid: it must be an integer"),
    (["algo.learn_alpha=maybe"], "algo.learn_alpha='maybe' is invalid: it must be true or false"),
    (
        ["algo.target_entropy=abc"],
        "algo.target_entropy='abc' is invalid: it must be 'auto' or a number",
    ),
    (["env.kwargs.tolerance=-1"], "env.kwargs.tolerance=-1 is invalid: it must be > 0"),
    (["env=stairs", "env.kwargs.n_steps=0"], "env.kwargs.n_steps=0 is invalid: it must be >= 1"),
    (
        ["offpolicy.frames_per_batch=5000", "total_frames=1500"],
        "offpolicy.frames_per_batch=5000 is invalid: larger than the budget",
    ),
    (["offpolicy.utd_ratio=0"], "offpolicy.utd_ratio=0 is invalid: it must be > 0"),
    (["algo.lr=inf"], "algo.lr=inf is invalid: it must be a finite number"),
    (
        ["algo=td3", "algo.policy_delay=1.5"],
        "algo.policy_delay=1.5 is invalid: it must be an integer",
    ),
    (["env.max_episode_steps=0"], "env.max_episode_steps=0 is invalid: it must be >= 1"),
    (["env.max_episode_steps=-1"], "env.max_episode_steps=-1 is invalid: it must be >= 1"),
    (["progress=maybe"], "progress='maybe' is invalid: it must be 'auto' or true or false"),
    (
        ["runtime.eval_helper=maybe"],
        "runtime.eval_helper='maybe' is invalid: it must be 'auto' or true or false",
    ),
    (["runtime.device=cpu:7"], "runtime.device='cpu:7' is invalid: use cpu, cuda, cuda:N or mps"),
    (["runtime.device=tpu"], "runtime.device='tpu' is invalid: use cpu, cuda, cuda:N or mps"),
    (["+unknownkey=1"], "unknownkey=1 is invalid: unknownkey is not a key of sacrl's config"),
    (["total_frames=1.5"], "total_frames=1.5 is invalid: it must be an integer"),
    (
        ["offpolicy.frames_per_batch=2.5"],
        "offpolicy.frames_per_batch=2.5 is invalid: it must be an integer",
    ),
    (
        ["env=ant_3leg", "env.kwargs.disabled_legs=[5]"],
        "env.kwargs.disabled_legs=[5] is invalid: entry 0",
    ),
    (["logger=wandb", "logger.wandb.mode=on"], "logger.wandb.mode='on' is invalid: use one of"),
    (
        ["algo=redq", "runtime.seeds_per_process=2"],
        "runtime.seeds_per_process=2 is invalid: this run's algo",
    ),
]


@pytest.mark.parametrize("overrides,line", BAD, ids=[" ".join(o) for o, _ in BAD])
def test_a_bad_value_is_one_line_naming_key_value_and_rule(overrides, line):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(*overrides, tiny=False))
    message = str(err.value)
    assert message.startswith(line), message
    assert "\n" not in message


@pytest.mark.parametrize(
    "override,suggestion",
    [
        ("+algo.lrr=1e-3", "did you mean algo.lr?"),
        ("+env.kwargs.tolerence=0.1", "did you mean env.kwargs.tolerance?"),
        ("+total_frame=100", "did you mean total_frames?"),
        ("+eval.episode=3", "did you mean eval.episodes?"),
        ("+episodes=3", "did you mean eval.episodes?"),  # a key given a level up
    ],
)
def test_an_unknown_key_gets_did_you_mean(override, suggestion):
    with pytest.raises(ConfigError, match="is not a key") as err:
        validate(make_cfg(override, tiny=False))
    assert str(err.value).endswith(suggestion)


def test_zero_periods_mean_never_and_are_allowed():
    validate(make_cfg("eval.every=0", "offpolicy.log_every=0", "ckpt_every=0", tiny=False))


def _arguments(fn, drop=("self", "env", "seeds", "device")) -> set[str]:
    params = inspect.signature(fn).parameters.values()
    return {
        p.name for p in params if p.kind is p.KEYWORD_ONLY or p.kind is p.POSITIONAL_OR_KEYWORD
    } - set(drop)


def _keys(model) -> set[str]:
    return {f.alias or name for name, f in model.model_fields.items()} - {"_target_", "_partial_"}


NATIVE = ["sacrl.algos.sac.SAC", "sacrl.algos.td3.TD3", "sacrl.algos.sac_v.SACV"]


@pytest.mark.parametrize("target", [*NATIVE, "sacrl.algos.torchrl_loss.TorchRLLoss"])
def test_an_algo_schema_has_its_constructors_arguments(target):
    assert _keys(algo_schema.BY_TARGET[target]) == _arguments(get_object(target))


@pytest.mark.parametrize("algo", ALGOS)
def test_each_algo_yaml_is_its_schema_exactly(algo):
    """Every key of conf/algo/<algo>.yaml is in its model and every model key in the YAML
    (a default lives in the YAML only)."""
    cfg = make_cfg(f"algo={algo}", tiny=False)
    model = algo_schema.model_for(dict(cfg.algo))
    if model is algo_schema.Unknown:
        pytest.skip(f"{algo}: not a sacrl algorithm")
    assert set(cfg.algo) - {"_target_", "_partial_"} == _keys(model)


ENV_BASES = {
    "sacrl/AntLegs-v0": AntEnv,
    "sacrl/AntStairs-v0": AntEnv,
    "sacrl/Reacher-v0": ReacherEnv,
}


@pytest.mark.parametrize("env_id", sorted(env_schema.KWARGS))
def test_an_env_schema_names_only_arguments_its_env_takes(env_id):
    if env_id == "sacrl/DrakeReach-v0":
        pytest.importorskip("pydrake")
    spec = gym.spec(env_id)
    cls = (
        spec.entry_point
        if callable(spec.entry_point)
        else gym.envs.registration.load_env_creator(spec.entry_point)
    )
    takes = _arguments(cls)
    if env_id in ENV_BASES:  # **kwargs go on to gymnasium's env
        takes |= _arguments(ENV_BASES[env_id])
    model = env_schema.KWARGS[env_id]
    assert _keys(model) <= takes
    assert model.episode_limit == spec.max_episode_steps


def test_the_schema_legs_are_the_ants():
    from sacrl.envs.ant import LEGS

    assert tuple(env_schema.LEGS) == tuple(LEGS)


@pytest.mark.parametrize("override", ["algo.lr=-1", "+algo.lrr=1e-3", "seed=-1"])
def test_the_cli_refuses_before_torch_and_leaves_no_folder(override, tmp_path):
    out = sacrl(override, cwd=tmp_path, env={"PYTHONPROFILEIMPORTTIME": "1"})
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if not ln.startswith("import time:")]
    assert lines == [lines[0]] and lines[0].startswith(
        "sacrl: error: " + override.lstrip("+").split("=")[0]
    )
    imported = {
        ln.split("|")[-1].strip() for ln in out.stderr.splitlines() if ln.startswith("import time:")
    }
    assert "sacrl.schema" in imported  # the profile works, and the check ran
    assert not {"torch", "torchrl", "mujoco"} & imported
    assert list(tmp_path.iterdir()) == []  # no outputs/ at all


def test_the_cli_does_not_touch_a_folder_that_holds_a_run(tmp_path):
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    (run / "config.yaml").write_text("seed: 0\n")
    (run / ".hydra" / "config.yaml").write_text("seed: 0\n")
    out = sacrl(f"hydra.run.dir={run}", "seed=5", cwd=tmp_path)
    assert out.returncode == 2 and "already holds a run" in out.stderr
    assert (run / ".hydra" / "config.yaml").read_text() == "seed: 0\n"  # Hydra did not rewrite it


@pytest.mark.parametrize(
    "old,new",
    [
        ("init_random_frames=500", "offpolicy.init_random_frames=500"),
        ("eval_every=5000", "eval.every=5000"),
        ("threads=1", "runtime.threads=1"),
        ("offpolicy.env_workers=2", "runtime.env_workers=2"),
        ("eval_split=false", "runtime.eval_helper=false"),
    ],
)
def test_a_key_at_its_old_place_names_its_new_one(tmp_path, old, new):
    """Keys that moved (under offpolicy., eval., runtime.): the old spelling stops with one
    line that gives the new one (Hydra's own error would say only "not in struct")."""
    out = sacrl(old, "seed=1", cwd=tmp_path)
    assert out.returncode == 2 and list(tmp_path.iterdir()) == []
    key = old.split("=")[0]
    assert out.stderr.strip() == f"sacrl: error: {old} is invalid: {key} moved; use {new}"


@pytest.mark.parametrize("old", ["eval_overlap=true", "offpolicy.collect_overlap=true",
                                 "algo.compile=true", "algo.precision=bf16"])  # fmt: skip
def test_a_removed_option_is_refused_in_one_line(tmp_path, old):
    out = sacrl(old, cwd=tmp_path)
    assert out.returncode == 2 and list(tmp_path.iterdir()) == []
    line = out.stderr.strip()
    assert line.startswith(f"sacrl: error: {old} is invalid: {old.split('=')[0]} was removed")
    assert "\n" not in line


def test_a_moved_key_in_a_config_file_names_its_new_one():
    """The same line from the schema, for a key that reaches it (a user's own YAML)."""
    with pytest.raises(ConfigError) as err:
        validate(make_cfg("+eval_episodes=3", tiny=False))
    assert str(err.value) == "eval_episodes=3 is invalid: eval_episodes moved; use eval.episodes=3"
