"""A long batch that tests/test_batch.py interrupts with SIGINT.

``python tests/interrupt_batch.py KIND WORKERS ADDRESS OUT MARKERS``: every task writes its
worker's pid to ``MARKERS/<i>.pid`` (atomically: a marker that exists holds its pid) and sleeps
an hour, far longer than the test waits; the results go to ``OUT`` (atomically) only when the
whole batch has finished.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path


def sleeper(arg: tuple[str, int]) -> int:
    """Note this worker's pid, then sleep far longer than the test waits."""
    markers, i = arg
    # Written beside, then renamed: the test never reads a marker that is still empty.
    partial = Path(markers, f"{i}.partial")
    partial.write_text(str(os.getpid()))
    os.replace(partial, Path(markers, f"{i}.pid"))
    time.sleep(3600)
    return i


def main() -> None:
    from crawler_env.common.io import atomic_open
    from crawler_env.runs.batch import Backend, run_batch

    kind, workers, address, out, markers = sys.argv[1:6]
    backend = Backend(kind, int(workers), None if address == "-" else address)
    results = run_batch(sleeper, [(markers, i) for i in range(8)], backend=backend)
    with atomic_open(out) as fh:
        json.dump(results, fh)


if __name__ == "__main__":
    main()
