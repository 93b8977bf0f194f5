"""What ``algo.compile=true`` costs and gains for SAC: the first call and the steady update rate,
eager against compiled with a cold Inductor cache (a new machine) and with a warm one (a
later run on the same machine).

Each measurement is a fresh process (``bench/update_rate.py --one``); the cold run gets an
empty ``TORCHINDUCTOR_CACHE_DIR``, the warm run reuses it.

    python bench/compile_cost.py --envs reacher ant
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
RESULTS = HERE / "results"


def one(env: str, extra: list[str], cache: str, threads: int) -> dict:
    cmd = [sys.executable, str(HERE / "update_rate.py"), "--one", "--algos", "sac"]
    cmd += ["--envs", env, "--threads", str(threads), "--updates", "300", "--", *extra]
    run_env = {**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache}
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=run_env)
    if out.returncode:
        raise SystemExit(out.stderr[-3000:])
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["process_s"] = time.perf_counter() - t0
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    sizes = ["algo.hidden_sizes=[256,256]"]
    compiled = [*sizes, "algo.compile=true"]
    rows = []
    for env in args.envs:
        with tempfile.TemporaryDirectory() as cache:
            runs = {
                "eager": one(env, sizes, cache, args.threads),
                "compiled, cold cache": one(env, compiled, cache, args.threads),
                "compiled, warm cache": one(env, compiled, cache, args.threads),
            }
        for mode, r in runs.items():
            rows.append({"env": env, "mode": mode, **r})
            print(f"{env} {mode}: first call {r['first_call_s']:.2f} s, "
                  f"{r['updates_per_s']:.1f} updates/s", flush=True)  # fmt: skip
    command = "python bench/compile_cost.py " + " ".join(sys.argv[1:])
    lines = [
        "# torch.compile for the SAC update: first call and steady rate",
        "",
        f"`{command}` ({time.strftime('%Y-%m-%d')}; batch 256, 256-256, torch threads "
        f"{args.threads}, 300 timed updates after 21; one process each)",
        "",
        "| env | mode | first update (s) | updates/s | whole process (s) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['mode']} | {r['first_call_s']:.2f} | {r['updates_per_s']:.1f} "
            f"| {r['process_s']:.1f} |"
        )
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "compile_cost.json").write_text(json.dumps({"command": command, "rows": rows}))
    (RESULTS / "compile_cost.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
