"""The paper's study: Shibabw & Tamiru's six cases through the co-simulation master.

    python -m study --ssp build/SpaceRobot.ssp --out results      # what `make run` runs

Modules: ``run`` (the six runs, tables, report), ``metrics`` (ITAE, steady state, chattering),
``figures`` (Fig. 3c, 6-11), ``paper`` (the paper's published numbers), ``fit`` (the initial
deviation fitted to Table 4). The cases themselves: ``spacerobot.scenarios``.
"""
