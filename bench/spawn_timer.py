"""Time whole processes from a small launcher (used by bench/run.py for the cold-start table).

    python -I -S bench/spawn_timer.py PLAN.json

PLAN.json: {"cwd": "...", "runs": 5, "commands": [["name", ["argv", ...]], ...]}. Each command
is run once as a warm-up, then `runs` rounds with every command once per round (interleaved,
so that a noisy moment hits all of them alike). Prints one JSON object: per command, the
warm-up and the list of runs, each with wall s, user+sys s, peak RSS MiB and exit code.

Only the standard library is imported, and the launcher stays small: Linux counts the
memory of the forking process in a child's peak RSS (ru_maxrss), so forking from the big
benchmark process would inflate every child's figure by that process's size.
"""
import json
import os
import sys
import tempfile
import time


def run_once(argv, cwd):
    with tempfile.TemporaryFile() as err:
        devnull = os.open(os.devnull, os.O_RDWR)
        t = time.perf_counter()
        pid = os.fork()
        if pid == 0:
            try:
                os.chdir(cwd)
                os.dup2(devnull, 0)
                os.dup2(devnull, 1)
                os.dup2(err.fileno(), 2)
                os.execv(argv[0], argv)
            finally:
                os._exit(127)
        _, status, ru = os.wait4(pid, 0)
        wall = time.perf_counter() - t
        os.close(devnull)
        err.seek(0)
        lines = err.read().decode(errors="replace").strip().splitlines()
    return {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "peak_mib": ru.ru_maxrss / 1024.0,
            "rc": os.waitstatus_to_exitcode(status), "stderr_tail": lines[-1] if lines else ""}


def main():
    with open(sys.argv[1]) as fh:
        plan = json.load(fh)
    out = {}
    live = []
    for name, argv in plan["commands"]:
        r = run_once(argv, plan["cwd"])
        out[name] = {"warmup": r, "runs": []}
        if r["rc"] == 0:
            live.append((name, argv))
    for k in range(plan["runs"]):
        for name, argv in live:
            out[name]["runs"].append(run_once(argv, plan["cwd"]))
        print(f"  cold: round {k + 1}/{plan['runs']} done", file=sys.stderr, flush=True)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
