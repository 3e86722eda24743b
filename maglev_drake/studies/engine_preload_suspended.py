"""The compiled-engine workers' preload of a suspended-vehicle study: the rigid warm-up of
:mod:`~maglev_drake.studies.engine_preload` (run by its import), then the suspended vehicle's."""

from maglev_drake.studies.engine_preload import warm_up

warm_up(suspended=True)
