"""The benchmarks, profiling aids and analyses of the workspace. Not a product package.

Run from the repository with the workspace's interpreter, ``.venv/bin/python -m bench ...``
(``make bench``, ``make bench-<name>``; bench.catalog lists the benchmarks). The product is
imported through its installed packages (``boom_bringup.ros_graph``, ...).

    bench/__main__.py        the runner: the standard set, or the benchmarks named
    bench/catalog.py         the benchmarks, their standard commands and targets
    bench/stats.py           the statistics every benchmark reports with
    bench/result.py          a result: figures against targets, out/bench/<name>.json
    bench/machine.py         machine facts, /proc counters, an absolute sleep
    bench/results_md.py      docs/RESULTS.md from the kept results (bench/results/*.json)
    bench/offline.py, graph.py, floor.py, record.py, live_view.py, view_copies.py,
    watchdog.py              the benchmarks
    bench/topic_load.py      the load generator of the recorder benchmark
    bench/profiling/         profile_graph.py: where a lockstep period of the graph goes
    bench/analysis/          live_view_pool.py: paired and pooled figures of saved live-view
                             results; imc_floor.py: the roll error floor of the IMC setpoint
"""
