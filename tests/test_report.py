"""``sacrl.report`` on run folders written by hand: statistics, switches, left-out runs."""

from __future__ import annotations

import csv
import itertools
import json
import shutil

import matplotlib.image
import numpy as np
import pytest
from omegaconf import OmegaConf

from sacrl.report import main, make_report
from sacrl.reporting import plots, stats
from sacrl.reporting.runs import (
    RETURN,
    TRAIN_RETURN,
    DuplicateSeedError,
    Group,
    Run,
    find_runs,
    group_runs,
)
from sacrl.reporting.switch import find_switch


def write_run(
    path,
    seed,
    evals,
    total=None,
    status="done",
    algo="sac",
    legs=None,
    extra=None,
    extra_key="eval/stair_step",
    wall=0.01,
    train=None,
):
    """A run folder: config.yaml, metrics.csv with one eval row per (frames, return)."""
    path.mkdir(parents=True)
    frames = [f for f, _ in evals]
    cfg = {
        "seed": seed,
        "total_frames": total or frames[-1],
        "algo": {"_target_": f"sacrl.algos.{algo}.make_{algo}", "lr": 3e-4},
        "env": {"name": "ant", "id": "sacrl/AntLegs-v0"},
        "runtime": {"threads": 1},
    }
    OmegaConf.save(OmegaConf.create(cfg), path / "config.yaml")
    columns = ["frames", "episodes", "wall_s", "eval/return_mean", "working_legs", extra_key]
    with open(path / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns + ([] if train is None else ["train/episode_return"]))
        for i, (fr, ret) in enumerate(evals):
            lg = "" if legs is None else legs[i]
            ex = "" if extra is None else extra[i]
            tr = [] if train is None else [train[i]]
            w.writerow([fr, fr // 50, fr * wall, ret, lg, ex, *tr])
    (path / "status.json").write_text(json.dumps({"status": status}))
    return path


def test_iqm_and_bootstrap():
    assert stats.iqm([1, 2, 3, 4]) is None
    assert stats.iqm([10, 1, 2, 3, -50]) == pytest.approx(2.0)  # middle three of five
    assert stats.iqm(range(8)) == pytest.approx(np.mean([2, 3, 4, 5]))
    lo, hi = stats.bootstrap_ci([1.0, 2.0, 3.0, 4.0])
    assert 1.0 <= lo < 2.5 < hi <= 4.0
    assert stats.bootstrap_ci([1.0, 2.0, 3.0, 4.0]) == (lo, hi)  # seeded: same report twice
    assert stats.bootstrap_ci([5.0]) == (5.0, 5.0)


def test_curves_on_a_common_axis_keep_to_the_range_every_seed_has():
    a = (np.array([0.0, 10.0]), np.array([0.0, 10.0]))
    b = (np.array([0.0, 5.0]), np.array([2.0, 4.0]))
    grid, values = stats.on_common_axis([a, b])
    assert grid.tolist() == [0.0, 5.0]  # not 10: seed b has no data there
    assert values.tolist() == [[0.0, 5.0], [2.0, 4.0]]
    late = (np.array([2.0, 8.0]), np.array([1.0, 1.0]))
    grid, values = stats.on_common_axis([a, late], np.linspace(0.0, 10.0, 11))
    assert grid.tolist() == [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0] and not np.isnan(values).any()


def test_mean_over_seeds_is_drawn_only_where_every_seed_has_data(tmp_path):
    long = [(f, -20.0 + f / 100) for f in range(100, 1001, 100)]
    write_run(tmp_path / "fast", 0, long)
    write_run(tmp_path / "slow", 1, long[:5], total=1000, wall=0.02)  # done before the budget
    (group,) = group_runs(find_runs([tmp_path]))[0]
    grid, mean, lo, hi = plots.group_band(group, RETURN, "frames")
    assert grid.min() == 100 and grid.max() == 500
    grid, mean, lo, hi = plots.group_band(group, RETURN, "wall_s")
    assert grid.min() == pytest.approx(2.0) and grid.max() == pytest.approx(10.0)
    assert not np.isnan(mean).any()
    assert mean[0] == pytest.approx((-18.0 - 19.0) / 2)  # at 2 s: frame 200 and frame 100
    assert mean[-1] == pytest.approx((-10.0 - 15.0) / 2)  # at 10 s: both seeds' last
    make_report([tmp_path], tmp_path / "out")
    assert "where every seed of the group has data" in (tmp_path / "out" / "report.md").read_text()


def test_groups_finals_iqm_and_left_out_runs(tmp_path):
    for seed, final in enumerate([100.0, 200.0, 300.0, 400.0, 1000.0]):
        write_run(tmp_path / f"sac{seed}", seed, [(500, 0.0), (1000, final)])
    write_run(tmp_path / "td3_0", 0, [(500, 1.0), (1000, 2.0)], algo="td3")
    write_run(tmp_path / "dead", 3, [(500, 1.0)], total=1000, status="running", algo="td3")
    write_run(tmp_path / "bad", 4, [(500, 1.0)], total=1000, status="failed", algo="td3")
    (tmp_path / "bad" / "status.json").write_text(
        json.dumps({"status": "failed", "error": "ValueError: boom"})
    )
    record = make_report([tmp_path], tmp_path / "out")
    groups = {g["group"]: g for g in record["groups"]}
    assert set(groups) == {"sac on ant", "td3 on ant"}
    sac = groups["sac on ant"]
    assert sac["n"] == 5 and sac["mean"] == pytest.approx(400.0)
    assert sac["iqm"] == pytest.approx(300.0)  # 200, 300, 400
    assert sac["std"] == pytest.approx(np.std([100, 200, 300, 400, 1000], ddof=1))
    assert groups["td3 on ant"]["n"] == 1
    why = {r["run"].rsplit("/", 1)[-1]: r["why"] for r in record["left_out"]}
    assert set(why) == {"dead", "bad"}
    assert "did not finish" in why["dead"] and "frame 500 of 1000" in why["dead"]
    assert "boom" in why["bad"]
    text = (tmp_path / "out" / "report.md").read_text()
    assert "Runs left out" in text and "boom" in text
    # --unfinished: the run still going counts as it stands (its last evaluation, 1.0 at
    # frame 500); the failed one stays out
    assert main([str(tmp_path), "--out", str(tmp_path / "partial"), "--unfinished"]) == 0
    record = json.loads((tmp_path / "partial" / "report.json").read_text())
    td3 = {g["group"]: g for g in record["groups"]}["td3 on ant"]
    assert td3["n"] == 2 and td3["mean"] == pytest.approx(1.5) and td3["frames"] == [500, 1000]
    assert [r["run"].rsplit("/", 1)[-1] for r in record["left_out"]] == ["bad"]
    assert [u.rsplit("/", 1)[-1] for u in record["unfinished"]] == ["dead"]
    assert "dead (seed 3): frame 500 of 1000" in (tmp_path / "partial" / "report.md").read_text()


def test_leg_switch_drop_and_recovery(tmp_path):
    evals = [(1000, 500.0), (2000, 1000.0), (2000, 200.0), (3000, 800.0), (4000, 950.0)]
    legs = [4, 4, 3, 3, 3]
    run = write_run(tmp_path / "r", 0, evals, legs=legs)
    (r,) = find_runs([run])
    sw = find_switch(r)
    assert (sw.frames, sw.before, sw.after, sw.drop) == (2000, 1000.0, 200.0, 800.0)
    assert sw.recovery_frames == 2000  # 950 >= 90% of 1000 at frame 4000
    assert sw.episodes == 40  # the episodes column at the switch's row
    record = make_report([run], tmp_path / "out")
    assert record["switches"][0]["frames to 90% of before"] == "2000"


def test_a_switched_run_beside_one_that_started_switched_at_equal_frames_since(tmp_path):
    """Report 001's comparison: the pretrained runs (4 legs to frame 2000, then 3) against
    runs with 3 legs from the start, at the same frames on 3 legs, over seeds."""
    pre = [(1000, 500.0), (2000, 1000.0), (2000, 200.0), (3000, 600.0), (4000, 900.0)]
    for seed, bump in ((0, 0.0), (1, 100.0)):
        evals = [(f, r + bump) for f, r in pre]
        write_run(tmp_path / "pre" / f"s{seed}", seed, evals, legs=[4, 4, 3, 3, 3])
        scratch = [(1000, 100.0 + bump), (2000, 300.0 + bump), (3000, 400.0)]
        run = write_run(tmp_path / "scratch" / f"s{seed}", seed, scratch, legs=[3, 3, 3])
        cfg = OmegaConf.load(run / "config.yaml")
        cfg.env.name = "ant_3leg"  # its own group
        OmegaConf.save(cfg, run / "config.yaml")
    record = make_report([tmp_path / "pre", tmp_path / "scratch"], tmp_path / "out")
    got = {(r["group"], r["frames_since_switch"]): r for r in record["since_switch"]}
    labels = {g for g, _ in got}
    (scratch,) = [g for g in labels if "ant_3leg" in g]
    (pre,) = labels - {scratch}
    assert {x for _, x in got} == {1000.0, 2000.0}  # the range both have (scratch: no 0)
    # 1000 and 2000 frames since: pretrained at frames 3000 and 4000, scratch 1000 and 2000
    assert [got[pre, x]["mean"] for x in (1000.0, 2000.0)] == [650.0, 950.0]
    assert [got[scratch, x]["mean"] for x in (1000.0, 2000.0)] == [150.0, 350.0]
    assert got[pre, 1000.0]["n"] == 2
    assert (got[pre, 1000.0]["ci_low"], got[pre, 1000.0]["ci_high"]) == (600.0, 700.0)
    assert (tmp_path / "out" / "return_since_switch.png").exists()
    assert "frames since" in (tmp_path / "out" / "report.md").read_text()


def test_window_means_since_the_switch_average_each_seed_then_the_seeds(tmp_path):
    """Report 001's comparison over windows of 3-leg frames: each seed's mean over the
    evaluations inside a window (not the one right at the switch), then over seeds."""
    for seed, bump in ((0, 0.0), (1, 100.0)):
        since = [(500 * i, 100.0 + 200 * i + bump) for i in range(1, 7)]  # 300, 500, ... 1300
        since[-2:] = [(2500, 950.0 + bump), (3000, 1000.0 + bump)]
        evals = [(1000, 500.0), (2000, 1000.0), (2000, 200.0)]
        evals += [(2000 + x, r) for x, r in since]
        write_run(tmp_path / "pre" / f"s{seed}", seed, evals, legs=[4, 4] + [3] * 7)
    scratch = [(500 * i, 100.0 * i) for i in range(1, 7)]
    run = write_run(tmp_path / "scratch" / "s0", 0, scratch, legs=[3] * 6)
    cfg = OmegaConf.load(run / "config.yaml")
    cfg.env.name = "ant_3leg"
    OmegaConf.save(cfg, run / "config.yaml")
    record = make_report([tmp_path / "pre", tmp_path / "scratch"], tmp_path / "out")
    got = {(r["group"], tuple(r["window"])): r for r in record["since_windows"]}
    windows = [(0.0, 1000.0), (1000.0, 2000.0), (2000.0, 3000.0)]
    assert {w for _, w in got} == set(windows)
    (pre,) = {g for g, _ in got if "ant_3leg" not in g}
    # seed 0 since the switch: 300 500 | 700 900 | 950 1000 (the 200 at 0 frames since: none)
    assert [got[pre, w]["seed_means"] for w in windows] == [[400, 500], [800, 900], [975, 1075]]
    assert [got[pre, w]["mean"] for w in windows] == [450, 850, 1025]
    assert (got[pre, windows[0]]["ci_low"], got[pre, windows[0]]["ci_high"]) == (400, 500)
    (scratch,) = {g for g, _ in got if "ant_3leg" in g}
    assert [got[scratch, w]["mean"] for w in windows] == [150, 350, 550]
    assert got[scratch, windows[0]]["n"] == 1
    assert "Over windows of frames since the switch" in (tmp_path / "out" / "report.md").read_text()


def test_never_recovered_and_env_keys(tmp_path):
    evals = [(1000, 10.0), (1000, 1.0), (2000, 5.0)]
    run = write_run(tmp_path / "r", 0, evals, legs=[4, 3, 3], extra=[1, 2, 4])
    (r,) = find_runs([run])
    assert find_switch(r).recovery_frames is None
    make_report([run], tmp_path / "out")
    text = (tmp_path / "out" / "report.md").read_text()
    assert "not recovered" in text
    assert "eval/stair_step" in text and (tmp_path / "out" / "eval_stair_step.png").exists()


def test_single_run_report_and_cli_errors(tmp_path, capsys):
    run = write_run(tmp_path / "one", 0, [(100, -5.0), (200, -4.0)])
    assert main([str(run)]) == 0
    assert (run / "report.md").exists() and (run / "return_frames.png").exists()
    assert not (run / "train_return_frames.png").exists()  # no train/episode_return column
    assert main([str(tmp_path / "missing")]) == 2
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2


def test_a_setting_added_to_sacrl_between_runs_does_not_split_a_group(tmp_path):
    old = write_run(tmp_path / "old", 0, [(100, -5.0)])
    new = write_run(tmp_path / "new", 1, [(100, -4.0)])
    cfg = OmegaConf.load(new / "config.yaml")
    cfg.eval_video = False  # a key the older run's config does not have
    OmegaConf.save(cfg, new / "config.yaml")
    other = write_run(tmp_path / "other", 2, [(100, -3.0)])
    cfg = OmegaConf.load(other / "config.yaml")
    cfg.algo.lr = 1e-3  # a real difference
    OmegaConf.save(cfg, other / "config.yaml")
    groups = {g["group"]: g["n"] for g in make_report([old, new, other], tmp_path / "o")["groups"]}
    assert groups == {"sac on ant (algo.lr=0.0003)": 2, "sac on ant (algo.lr=0.001)": 1}


def grid(root, finals=(-5.0, -4.0)):
    """Two seeds of one config in the folders ``root/s0``, ``root/s1``."""
    for seed, final in enumerate(finals):
        write_run(root / f"s{seed}", seed, [(100, -9.0), (200, final)])
    return root


def test_a_seed_in_two_copies_of_a_grid_is_refused(tmp_path, capsys):
    grid(tmp_path / "a")
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    with pytest.raises(DuplicateSeedError):
        make_report([tmp_path / "a", tmp_path / "b"], tmp_path / "out")
    assert main([str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "o")]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sac on ant" in err and "seed 0" in err
    assert str(tmp_path / "a" / "s0") in err and str(tmp_path / "b" / "s0") in err


def test_one_folder_reached_twice_counts_once(tmp_path):
    root = grid(tmp_path / "a")
    (tmp_path / "link").symlink_to(root)
    for folders in ([root, root], [root, root / "s1"], [root, tmp_path / "link"]):
        (group,) = make_report(folders, tmp_path / "out")["groups"]
        assert group["n"] == 2 and sorted(group["seeds"]) == [0, 1]


def md_table_after(text, heading):
    """The first Markdown table after ``## heading``, as {first column: {column: cell}}."""
    lines = text.split(f"## {heading}", 1)[1].splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("|"))
    table = list(itertools.takewhile(lambda line: line.startswith("|"), lines[first:]))
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in table]
    head, rows = cells[0], cells[2:]
    return {row[0]: dict(zip(head, row, strict=True)) for row in rows}


def test_best_of_a_lower_is_better_key_is_its_minimum(tmp_path):
    evals = [(100, -9.0), (200, -6.0), (300, -5.0)]
    run = write_run(tmp_path / "r", 0, evals, extra=[0.8, 0.05, 0.08], extra_key="eval/distance")
    step = write_run(tmp_path / "s", 0, evals, algo="td3", extra=[1, 3, 2])
    make_report([run, step], tmp_path / "out")
    text = (tmp_path / "out" / "report.md").read_text()
    table = md_table_after(text, "Env evaluation keys")
    assert table["sac on ant"]["eval/distance (final)"] == "0.08"
    assert table["sac on ant"]["eval/distance (best eval: lowest)"] == "0.05"
    assert table["td3 on ant"]["eval/stair_step (best eval: highest)"] == "3.00"


def test_done_is_finished_below_the_budget_and_diverged_is_its_own_category(tmp_path):
    evals = [(600, -9.0), (1200, -5.0)]
    write_run(tmp_path / "done", 0, evals, total=1500)
    write_run(tmp_path / "short", 1, evals, total=1500, status="stopped")
    write_run(tmp_path / "nan", 2, evals, total=1500, status="diverged")
    (tmp_path / "nan" / "status.json").write_text(
        json.dumps({"status": "diverged", "error": "loss is nan"})
    )
    record = make_report([tmp_path], tmp_path / "out")
    (group,) = record["groups"]
    assert group["seeds"] == [0] and group["frames"] == [1200]
    left = {r["run"].rsplit("/", 1)[-1]: r for r in record["left_out"]}
    assert set(left) == {"short", "nan"}
    assert left["short"]["category"] == "unfinished"
    assert left["short"]["why"] == "did not finish (stopped): frame 1200 of 1500"
    assert left["nan"]["category"] == "diverged"
    assert left["nan"]["why"] == "diverged at frame 1200 of 1500: loss is nan"
    table = md_table_after((tmp_path / "out" / "report.md").read_text(), "Runs left out")
    assert table[str(tmp_path / "nan")]["category"] == "diverged"


def test_a_legend_of_long_labels_is_not_clipped(tmp_path):
    long = " ".join(f"algo.setting_{i}=0.000{i}" for i in range(6))
    groups = []
    for i in range(4):
        run = write_run(tmp_path / f"r{i}", i, [(100, -9.0 + i), (200, -5.0 + i)])
        groups.append(Group(f"sac on ant ({long} seed_offset={i})", find_runs([run])))
    assert plots.plot(groups, RETURN, "frames", tmp_path / "long.png")
    image = matplotlib.image.imread(tmp_path / "long.png")[..., :3]
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    assert (border > 0.99).all()  # nothing drawn reaches the picture's edge: no clipping


def test_curves_against_episodes_and_the_training_return(tmp_path):
    rows = [(100, -9.0), (150, None), (200, -6.0), (250, None), (300, -5.0)]
    for seed in (0, 1):
        write_run(tmp_path / f"s{seed}", seed, rows, train=[-20.0 + seed, -15, "", -12, -10])
    (group,) = group_runs(find_runs([tmp_path]))[0]
    grid, mean, _, _ = plots.group_band(group, RETURN, "episodes")
    assert grid.tolist() == [2.0, 4.0, 6.0] and mean.tolist() == [-9.0, -6.0, -5.0]
    grid, mean, _, _ = plots.group_band(group, TRAIN_RETURN, "frames")
    assert grid.tolist() == [100.0, 150.0, 250.0, 300.0] and mean[0] == pytest.approx(-19.5)
    out = tmp_path / "out"
    assert main([str(tmp_path), "--x", "episodes", "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    for png in ("return_episodes.png", "train_return_episodes.png", "return_wall.png"):
        assert png in text and (out / png).exists()
    assert not (out / "return_frames.png").exists()
    make_report([tmp_path], tmp_path / "by_frames")
    assert (tmp_path / "by_frames" / "train_return_frames.png").exists()


def test_a_long_training_curve_goes_on_an_even_grid(tmp_path):
    rows = [(f, None) for f in range(10, 3001, 10)] + [(3010, -1.0)]
    train = [-100.0 + i / 10 for i in range(len(rows))]
    for seed in (0, 1):
        write_run(tmp_path / f"s{seed}", seed, [(f + seed, r) for f, r in rows], 3011, train=train)
    (group,) = group_runs(find_runs([tmp_path]))[0]
    grid, mean, _, _ = plots.group_band(group, TRAIN_RETURN, "frames")
    assert grid.size == plots.MAX_POINTS and grid[0] == 11 and grid[-1] == 3010
    assert not np.isnan(mean).any()


def test_a_runs_algo_is_named_by_its_target_and_an_adapters_by_its_loss(tmp_path):
    native = {"_target_": "sacrl.algos.sac.SAC"}
    adapter = {"_target_": "sacrl.algos.torchrl_loss.TorchRLLoss",
               "loss": {"_target_": "torchrl.objectives.REDQLoss"}}  # fmt: skip
    old = {"_target_": "sacrl.algos.td3.make_td3"}
    names = [Run(tmp_path, {"algo": a}, None, {}, None).algo for a in (native, adapter, old)]
    assert names == ["sac", "torchrl_loss:REDQLoss", "td3"]


def test_methods_at_equal_wall_time_take_each_seeds_latest_evaluation(tmp_path):
    """Report 004's comparison of methods that spend frames at different rates (SAC, ES):
    at equal wall time each seed counts with the evaluation it had by then; at equal frames
    there is no table when one method's first evaluation comes after the other's last."""
    for seed in (0, 1):
        evals = [(1000 * i, 100.0 * i + 100 * seed) for i in range(1, 6)]  # at 10 ... 50 s
        write_run(tmp_path / "sac" / f"s{seed}", seed, evals, wall=0.01)
    evals = [(100000 * i, 500.0 * i) for i in range(1, 6)]  # at 11, 22, 33, 44, 55 s
    write_run(tmp_path / "es" / "s0", 0, evals, algo="es", wall=0.00011)
    record = make_report([tmp_path / "sac", tmp_path / "es"], tmp_path / "out")
    assert {r["x"] for r in record["equal"]} == {"wall_s"}  # frames: 1000-5000 vs 100k-500k
    got = {(r["group"].split()[0], round(r["at"])): r for r in record["equal"]}
    sac = next(g for g, _ in got if "sac" in g)
    es = next(g for g, _ in got if "es" in g and "sac" not in g)
    # the points: 11 s (ES's first evaluation) to 50 s (SAC's last), rounded to seconds
    assert sorted({at for _, at in got}) == [11, 21, 30, 40, 50]
    assert [got[sac, at]["mean"] for at in (11, 21, 30, 40, 50)] == [150, 250, 350, 450, 550]
    assert got[sac, 11]["n"] == 2 and (got[sac, 11]["ci_low"], got[sac, 11]["ci_high"]) == (
        100,
        200,
    )
    assert [got[es, at]["mean"] for at in (11, 21, 30, 40, 50)] == [500, 500, 1000, 1500, 2000]
    assert "at equal wall time" in (tmp_path / "out" / "report.md").read_text()


def test_groups_at_equal_frames_over_the_range_they_share(tmp_path):
    a = [(1000 * i, 10.0 * i) for i in range(1, 5)]
    write_run(tmp_path / "a" / "s0", 0, a, wall=1.0)  # 1000 ... 4000 s
    b = [(1000 * i, -1.0 * i) for i in range(1, 3)]
    write_run(tmp_path / "b" / "s0", 0, b, algo="td3", wall=1.0)
    record = make_report([tmp_path / "a", tmp_path / "b"], tmp_path / "out")
    frames = [r for r in record["equal"] if r["x"] == "frames"]
    assert sorted({r["at"] for r in frames}) == [1000, 2000]  # b stops at 2000
    assert sorted(r["mean"] for r in frames) == [-2, -1, 10, 20]
    # 1000-2000 s: past 10 minutes the points are whole minutes
    wall = sorted({r["at"] for r in record["equal"] if r["x"] == "wall_s"})
    assert wall == [1020, 1260, 1500, 1740, 1980]
    assert "| 17 min | 21 min |" in (tmp_path / "out" / "report.md").read_text()


def test_more_columns_at_equal_wall_time_and_a_column_no_run_logs(tmp_path, capsys):
    """``--equal train/torso_spread``: report 004's exploration measure across methods."""
    write_run(tmp_path / "sac" / "s0", 0, [(1000, 1.0), (2000, 2.0)], wall=0.01,
              extra=[0.5, 0.7], extra_key="train/torso_spread")  # fmt: skip
    write_run(tmp_path / "es" / "s0", 0, [(100000, 5.0), (200000, 6.0)], algo="es",
              wall=0.0001, extra=[2.0, 3.0], extra_key="train/torso_spread")  # fmt: skip
    folders = [str(tmp_path / "sac"), str(tmp_path / "es")]
    assert main([*folders, "--out", str(tmp_path / "out"), "--equal", "train/torso_spread"]) == 0
    record = json.loads((tmp_path / "out" / "report.json").read_text())
    spread = [r for r in record["equal"] if r["key"] == "train/torso_spread"]
    assert {r["x"] for r in spread} == {"wall_s"}  # at 10-20 s; frames do not overlap
    assert sorted({(r["at"], r["mean"]) for r in spread}) == [
        (10, 0.5), (10, 2.0), (12, 0.5), (12, 2.0), (15, 0.5), (15, 2.0), (18, 0.5), (18, 2.0),
        (20, 0.7), (20, 3.0),
    ]  # fmt: skip
    assert main([*folders, "--out", str(tmp_path / "o2"), "--equal", "train/nothing"]) == 2
    assert "no run counted here logs a column 'train/nothing'" in capsys.readouterr().err


def test_groups_that_end_20x_apart_share_a_log_scale_frames_axis():
    sac, es = np.linspace(2500, 300_000, 120), np.linspace(2.4e6, 25e6, 10)
    assert plots.log_x([sac, es])  # SAC's budget beside ES's: 83x
    assert not plots.log_x([sac, np.linspace(2500, 600_000, 240)])  # 2x: linear
    assert not plots.log_x([np.linspace(0, 300_000, 5), es])  # a point at 0: linear
    assert not plots.log_x([es])


def test_latest_counts_the_last_started_run_of_a_seed_run_twice(tmp_path):
    import os

    first = write_run(tmp_path / "runs" / "a", 0, [(100, 1.0), (200, 2.0)])
    again = write_run(tmp_path / "runs" / "b", 0, [(100, 5.0), (200, 6.0)])
    write_run(tmp_path / "runs" / "c", 1, [(100, 3.0), (200, 4.0)])
    os.utime(first / "config.yaml", (1000, 1000))  # a started before b
    os.utime(again / "config.yaml", (2000, 2000))
    assert main([str(tmp_path / "runs"), "--out", str(tmp_path / "o1")]) == 2  # seed 0 twice
    record = make_report([tmp_path / "runs"], tmp_path / "o2", latest=True)
    (group,) = record["groups"]
    assert group["n"] == 2 and group["mean"] == pytest.approx(5.0)  # b's 6 and c's 4
    (gone,) = record["left_out"]
    assert gone["run"].endswith("a") and gone["category"] == "superseded"
    assert main([str(tmp_path / "runs"), "--latest", "--out", str(tmp_path / "o3")]) == 0


def test_report_options_take_sacrls_key_value_style_and_folders_may_hold_equals(tmp_path):
    write_run(tmp_path / "g" / "algo=sac,seed=0", 0, [(100, 1.0), (200, 2.0)])
    write_run(tmp_path / "g" / "algo=sac,seed=1", 1, [(100, 3.0), (200, 4.0)])
    assert main([str(tmp_path / "g" / "algo=sac,seed=0"), str(tmp_path / "g" / "algo=sac,seed=1"),
                 f"out={tmp_path / 'o'}", "latest=true", "x=episodes"]) == 0  # fmt: skip
    record = json.loads((tmp_path / "o" / "report.json").read_text())
    assert [g["n"] for g in record["groups"]] == [2]
    with pytest.raises(SystemExit, match="latest=maybe is invalid"):
        main([str(tmp_path / "g"), "latest=maybe"])
