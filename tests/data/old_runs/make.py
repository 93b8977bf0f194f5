"""Make the run folders of tests/test_old_run_folders.py with an older sacrl: run it with that
code on the path (commit 77df27d, the code the Ant studies were trained with):

    PYTHONPATH=<old checkout>/src python tests/data/old_runs/make.py <old checkout>

For each algo a tiny run stopped at 100 frames (config.yaml, metrics.csv, ckpt/last.pt), and
what that old code gives when it resumes it to 150 frames (expected.pt: metrics rows and the
algorithm's state), which the new code must reproduce bit for bit. Checkpoints are stored
gzipped (``*.pt.gz``: MuJoCo's state makes a checkpoint 225 KB, 31 KB compressed).
"""

import csv
import gzip
import shutil
import sys
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from sacrl import checkpoint as ckpt
from sacrl.app import config_dir
from sacrl.run import train

HERE = Path(__file__).parent
TINY = [
    "env=reacher",
    "algo.hidden_sizes=[8,8]",
    "init_random_frames=50",
    "frames_per_batch=25",
    "batch_size=16",
    "buffer_size=200",
    "log_every=50",
    "eval_every=100",
    "eval_episodes=1",
    "ckpt_every=100",
    "threads=1",
    "progress=false",
]
RUNS = {
    "sac": ["algo=sac"],
    "td3": ["algo=td3"],
    "sac_v": ["algo=sac_v"],
    "sac_k2": ["algo=sac", "seeds_per_process=2"],
    "sac_torchrl": ["algo=sac", "algo.impl=torchrl"],
    "td3_torchrl": ["algo=td3", "algo.impl=torchrl"],
}


def cfg(overrides, frames):
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose("config", overrides=[*TINY, *overrides, f"total_frames={frames}"])


def rows(run_dir):
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def main(old: str) -> None:
    torch.set_num_threads(1)
    for name, overrides in RUNS.items():
        folder = HERE / name
        shutil.rmtree(folder, ignore_errors=True)
        train(cfg(overrides, 100), folder)
        for best in folder.rglob("best.pt"):
            best.unlink()
        work = Path("/tmp") / f"old_run_{name}"
        shutil.rmtree(work, ignore_errors=True)
        shutil.copytree(folder, work)
        train(cfg(overrides, 150), work)
        seeds = sorted(p for p in work.glob("seed*") if p.is_dir()) or [work]
        expected = {
            p.name if p != work else "": {
                "rows": rows(p),
                "algo": ckpt.load(p / "ckpt" / ckpt.LAST)["algo"],
            }
            for p in seeds
        }
        expected["commit"] = old
        torch.save(expected, folder / "expected.pt")
    for pt in HERE.rglob("*.pt"):
        pt.with_name(pt.name + ".gz").write_bytes(gzip.compress(pt.read_bytes(), mtime=0))
        pt.unlink()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "77df27d")
