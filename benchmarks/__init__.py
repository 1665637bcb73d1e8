"""Side-by-side measurements, each run as ``python -m benchmarks.<study>`` from the repository
root; their commands and numbers are in ``benchmarks/RESULTS.md``.

Each study is a sequence of stage calls; what they share is in :mod:`benchmarks.harness`
(timing, aggregation, results file, table, options), :mod:`benchmarks.figures` and
:mod:`benchmarks.callbacks`, and the ModelBasedDDPG studies' settings in
:mod:`benchmarks.mbddpg_setup`.
"""
