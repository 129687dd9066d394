"""The paper's study: Shibabw & Tamiru's six cases through the co-simulation master.

    python -m study --ssp build/SpaceRobot.ssp --out results      # what `make run` runs

Modules, in pipeline order: ``run`` (the command line), ``runs`` (the six runs through the
master), ``measures`` (ITAE, steady state, chattering of one run), ``analysis`` (those numbers
for every case), ``verdicts`` (the verdicts a figure title or a report sentence states, computed
on a run and worded by itself), ``facts`` (every number and verdict the report states),
``tables`` (itae.csv/.md, steady_state.md, chattering.md), ``report`` (report.md from the facts
through the Jinja2 template ``templates/report.md.j2``), ``figures`` (Fig. 3c, 6-11); ``paper``
(the paper's published numbers), ``fit`` (the initial deviation fitted to Table 4), ``example``
(any robot: FSMC and SMC, a short report). The cases themselves: ``spacerobot.variants``.
"""
