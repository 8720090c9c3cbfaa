"""Re-check mutants that a ``mutmut run`` left alive against tests written since, fast: the
package and OCCT are imported once, each mutant runs in a forked child (``MUTANT_UNDER_TEST``
set, as mutmut's trampolines read it) with only the test files named for its module, ``-x``.

    python scripts/mutation_recheck.py --mutants mutants --names alive.txt --out recheck.json \\
        --tests propgeo_occ.properties.mass=tests/properties/test_moved.py,tests/properties/test_serialised.py

``alive.txt``: one mutant name per line (``mutmut results``). A mutant killed here was killed by
a test; one that survives still may be killed by a test not named (a lower bound). Each module's
files are first run without a mutant and must pass. Results: {name: killed | survived | timeout}.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

ARGS = ["-x", "-q", "-n", "0", "-p", "no:cacheprovider", "--no-header", "-o", "addopts="]


def _run(name: str, files: list[str], timeout: int) -> int:
    pid = os.fork()
    if pid == 0:
        import pytest

        os.environ["MUTANT_UNDER_TEST"] = name
        signal.alarm(timeout)
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os._exit(int(pytest.main(files + ARGS)))
    return pid


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mutants", required=True, help="mutmut's mutants/ folder")
    ap.add_argument("--names", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--tests", action="append", default=[], help="MODULE=file[,file...]")
    ap.add_argument("--timeout", type=int, default=150)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args(argv)
    files = {m: f.split(",") for m, f in (t.split("=", 1) for t in a.tests)}
    out_path = os.path.abspath(a.out)
    names = [line.split(":")[0].strip() for line in open(a.names) if line.strip()]
    os.chdir(a.mutants)
    sys.path.insert(0, os.getcwd())
    import pytest  # noqa: F401  (imported once, before the forks)

    import propgeo_occ

    assert os.path.abspath(propgeo_occ.__file__).startswith(os.getcwd()), "the mutated package is not the one imported"
    for module, fs in files.items():  # the tests must pass on the unmutated code
        pid = _run("", fs, a.timeout)
        _, status = os.waitpid(pid, 0)
        if not os.WIFEXITED(status) or os.WEXITSTATUS(status) != 0:
            print(f"{module}: {fs} do not pass without a mutant", file=sys.stderr)
            return 2
    done = json.load(open(out_path)) if os.path.exists(out_path) else {}
    todo = [n for n in names if n not in done and n.rsplit(".", 1)[0] in files]
    running: dict[int, str] = {}
    t0 = time.time()
    while todo or running:
        while todo and len(running) < a.workers:
            n = todo.pop(0)
            running[_run(n, files[n.rsplit(".", 1)[0]], a.timeout)] = n
        pid, status = os.wait()
        n = running.pop(pid)
        if os.WIFSIGNALED(status):
            done[n] = "timeout" if os.WTERMSIG(status) == signal.SIGALRM else f"signal {os.WTERMSIG(status)}"
        else:
            done[n] = "survived" if os.WEXITSTATUS(status) == 0 else "killed"
        if len(done) % 20 == 0:
            json.dump(done, open(out_path, "w"), indent=0)
            print(f"{len(done)} done, {time.time() - t0:.0f} s", flush=True)
    json.dump(done, open(out_path, "w"), indent=0)
    counts: dict[str, int] = {}
    for v in done.values():
        counts[v] = counts.get(v, 0) + 1
    print(counts)
    return 0


if __name__ == "__main__":
    sys.exit(main())
