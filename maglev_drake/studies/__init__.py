"""Studies on the models: trims and modes, time-domain runs, spectra, scenarios, sweeps.

``modes`` (mean-force trim, Drake linearisation), ``stability`` (coupled trim, modes from
H(Omega), speed map, onset, minimum damping), ``floquet`` (modes of the coupled Drake diagram),
``free_vibration`` (their time-domain check), ``simulate`` (one run sampled at 2000 Hz) with
``run_settings`` (its integrators and cost estimates, free of Drake),
``batch_simulate`` (many vehicles in one diagram), ``spectra`` (FFT peaks, beat, envelope),
``comfort`` (Sperling Wz, ISO 2631-1 a_w), ``scenarios`` (SCM quench, guideway irregularity)
with ``quench_runs`` (the runs of every single-SCM quench), ``step_log`` (the step log read
between steps),
``sweep`` (the paper's 189-case traversing method; its workers start from
``worker_preload``, or ``engine_preload`` / ``engine_preload_suspended`` on the compiled
engine), ``montecarlo`` (runs over
random coil lines and their statistics), ``matlab`` (.mat files of runs and sweeps).
Results are plain values and xarray Datasets; figures and reports are :mod:`maglev_drake.output`'s.

May import: :mod:`maglev_drake.config`, :mod:`maglev_drake.inputs`, :mod:`maglev_drake.em`,
:mod:`maglev_drake.dynamics` and ``maglev_drake.studies``. Never :mod:`maglev_drake.output` or
the CLI.
"""
