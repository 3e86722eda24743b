"""Studies on the Drake models: trim and modes, time-domain runs, spectra, sweeps.

``modes`` (trim, Drake linearisation), ``simulate`` (one run sampled at 2000 Hz),
``batch_simulate`` (many vehicles in one diagram), ``spectra`` (FFT peaks, beat, envelope),
``sweep`` (the paper's 189-case traversing method). Results are plain values and xarray
Datasets; drawing and writing reports is :mod:`maglev_drake.output`'s job.

May import: :mod:`maglev_drake.config`, :mod:`maglev_drake.em`, :mod:`maglev_drake.dynamics` and
``maglev_drake.studies``. Never :mod:`maglev_drake.output` or the CLI.
"""
