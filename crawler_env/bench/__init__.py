"""The benchmark suite of ``crawler bench``: one module per section, their shared types below.

* ``common``: the sizes of a run (``BenchConfig``), a row (``Row``) and its status rule, the
  report, interleaved rounds and paired ratios, the training-throughput measure, the machine;
* ``env`` (sections 1-3, 5), ``corrector`` (4), ``training`` (6, 8), ``gait_block`` (7, 9),
  ``sweep`` (10): the sections;
* ``suite``: every section in one run (``run_benchmarks``) and its ``BENCHMARKS.md``;
* ``soak``: the endurance run of ``scripts/soak.py``.
"""

from crawler_env.bench.common import (
    BenchConfig,
    BenchReport,
    Row,
    cpu_times,
    interleave,
    machine_info,
    measure_training_throughput,
    paired_ratio,
    steal_share,
)
from crawler_env.bench.corrector import bench_corrector, corrector_timings
from crawler_env.bench.env import (
    DEMO_ENV_KWARGS,
    SWIMMER_ID,
    DemoRecording,
    bench_closed_loop,
    bench_env_step,
    bench_physics,
    bench_vector,
    record_demo,
)
from crawler_env.bench.suite import METHOD, format_table, markdown, run_benchmarks, write_markdown
from crawler_env.bench.training import bench_training

__all__ = [
    "DEMO_ENV_KWARGS",
    "METHOD",
    "SWIMMER_ID",
    "BenchConfig",
    "BenchReport",
    "DemoRecording",
    "Row",
    "bench_closed_loop",
    "bench_corrector",
    "bench_env_step",
    "bench_physics",
    "bench_training",
    "bench_vector",
    "corrector_timings",
    "cpu_times",
    "format_table",
    "interleave",
    "machine_info",
    "markdown",
    "measure_training_throughput",
    "paired_ratio",
    "record_demo",
    "run_benchmarks",
    "steal_share",
    "write_markdown",
]
