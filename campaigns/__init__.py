"""Robustness campaigns: many co-simulations of one SSP over sampled parameter values.

    python -m campaigns run campaigns/examples/fsmc-vs-smc.toml --out results/campaign

Format, backends and outputs: docs/campaigns.md.
"""
