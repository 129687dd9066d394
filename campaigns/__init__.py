"""Robustness campaigns: many co-simulations of one SSP over sampled parameter values.

    python -m campaigns run campaigns/examples/fsmc-vs-smc.toml --out results/campaign

Knows no model: what varies, the designs compared and the metrics come from the campaign file (and
the preset it may name). Modules, one job each (format, backends, outputs: docs/campaigns.md):
    ``schema``     the campaign file's shape (pydantic): tables, keys, types, ranges, preset
    ``definition`` ``load()``: the file checked against the SSP, resolved into a ``Campaign``
    ``sampling``   drawing the samples, and each run's exact parameter values
    ``metrics``    signals over recorded columns and the metric functions, by name
    ``storage``    one Parquet row per finished run, the manifest, resume, the folder lock
    ``worker``     one run, in a supervised worker process (timeout, crash isolation)
    ``execution``  the local pool and the Dask backend, ``run()``
    ``analysis``   summary, worst cases, failures, plots
    ``cli``        ``python -m campaigns check|samples|run|rerun|analyse``
    ``errors``     CampaignError (bad input, exit 2) and RunError (cannot run, exit 1)
Nothing is imported here, so that ``campaigns.metrics`` needs only numpy.
"""
