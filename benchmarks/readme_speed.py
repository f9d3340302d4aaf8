"""Regenerate the README's speed section from the benchmarks' own output.

Runs each benchmark below as its own process (the order of the list), one after the other,
and writes what each printed, verbatim, between the README's markers
``<!-- speed:begin -->`` and ``<!-- speed:end -->``, headed by the date, the commit (with
``+dirty`` for uncommitted changes), the machine's cores and the load average before and
after each benchmark. The README is written atomically (a temporary file, then
``os.replace``); a benchmark that fails leaves the README as it was and the script exits 1.

    .venv/bin/python benchmarks/readme_speed.py [--quick] [--dry-run]

``--quick`` passes each benchmark smaller arguments (for a check that the pipeline works,
not for numbers to keep); ``--dry-run`` prints the section instead of writing it.
"""

from __future__ import annotations

import argparse
import datetime
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
README = HERE.parent / "README.md"
BEGIN, END = "<!-- speed:begin -->", "<!-- speed:end -->"

#: (script, arguments for the numbers kept, arguments with --quick)
BENCHMARKS = (
    ("engines.py", [], ["--duration", "3", "--batch", "8", "--repeat", "2"]),
    ("peers.py", [], ["--duration", "0.3", "--repeat", "2"]),
    ("growth.py", [], ["--runs", "4,8", "--durations", "0.3,0.6", "--sim-seconds", "2"]),
    ("dask_throughput.py", [], ["--n", "24"]),
)


def _commit() -> str:
    def git(*a):
        return subprocess.run(["git", *a], cwd=HERE.parent, capture_output=True,
                              text=True).stdout.strip()
    sha = git("rev-parse", "--short", "HEAD") or "unknown"
    return sha + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def section(quick: bool) -> str:
    """The README's speed section: each benchmark's output as it printed it."""
    today = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
    out = [BEGIN, "",
           f"Measured {today} at commit {_commit()} on {os.cpu_count()} cores by "
           f"`python benchmarks/readme_speed.py`"
           f"{' --quick (not numbers to keep)' if quick else ''}, which runs each benchmark "
           f"below and copies what it printed. The machine is shared: compare the ratios "
           f"within one output, not absolute times across them.", ""]
    for script, full, small in BENCHMARKS:
        args = small if quick else full
        before = os.getloadavg()[0]
        p = subprocess.run([sys.executable, str(HERE / script), *args], capture_output=True,
                           text=True, cwd=HERE.parent)
        if p.returncode != 0:
            raise SystemExit(f"error: benchmarks/{script} failed (exit {p.returncode}): "
                             f"{(p.stderr or p.stdout).strip().splitlines()[-1:]}")
        after = os.getloadavg()[0]
        cmd = " ".join(["python", f"benchmarks/{script}", *args])
        out += [f"`{cmd}` (load average {before:.2f} before, {after:.2f} after):", "",
                "```", p.stdout.rstrip(), "```", ""]
    out.append(END)
    return "\n".join(out)


def replace_section(text: str, new: str) -> str:
    """``text`` with the part between the markers (included) replaced by ``new``."""
    if BEGIN not in text or END not in text:
        raise SystemExit(f"error: {README.name} has no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + new + tail


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small arguments: a check, not numbers")
    ap.add_argument("--dry-run", action="store_true", help="print the section, write nothing")
    args = ap.parse_args(argv)
    new = section(args.quick)
    if args.dry_run:
        print(new)
        return 0
    text = replace_section(README.read_text(), new)
    tmp = README.with_name(README.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, README)
    print(f"wrote the speed section of {README}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
