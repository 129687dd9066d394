"""The paper's comparison as a campaign preset: FSMC against SMC on the same samples.

A campaign file names it with ``campaign.preset = "study.campaign:FSMC_VS_SMC"``
(``campaigns/examples/fsmc-vs-smc.toml`` does); the campaigns engine knows no robot, this
supplies what is the study's:

- designs: one per controller mode of the paper (``spacerobot.control.PAPER_MODES``), set through ``Controller.mode``;
- signals: ``e = q_des - q``, the tracking error per coordinate (m or rad), and ``u``, the
  actuation per channel (N or N.m);
- metrics: ``itae`` (the paper's ITAE, ∫ t |e| dt over the run, per coordinate),
  ``final_error`` (|e(T)|), and over the last ``WINDOW`` s ``peak_u``, ``rms_u``, ``tv_u``
  (total variation per second) and ``hf_u`` (share of u's power above ``CUTOFF``): the
  chattering measures;
- the comparison FSMC against SMC: in summary.csv (ratio of means, share of samples where FSMC's
  value is lower / equal) and as the campaign's answer, printed at its end and written to
  answer.csv / answer.txt (per metric the paired difference FSMC - SMC with its spread, and
  the verdict the samples give).

A campaign file may override any of these entries (docs/campaigns.md).
"""
from __future__ import annotations

from spacerobot.control import PAPER_MODES

WINDOW = 5.0   # s: peak, RMS and chattering over the last 5 s of the run
CUTOFF = 10.0  # Hz: hf_u = share of the actuation's power above this

FSMC_VS_SMC = {
    "designs": {mode: {"Controller.mode": mode} for mode in PAPER_MODES},
    "signals": {"e": "Trajectory.q_des.* - Plant.q.*", "u": "Controller.u.*"},
    "metrics": {
        "itae": {"function": "itae", "signal": "e"},
        "final_error": {"function": "final_abs", "signal": "e"},
        "peak_u": {"function": "peak_abs", "signal": "u", "window": WINDOW},
        "rms_u": {"function": "rms", "signal": "u", "window": WINDOW},
        "tv_u": {"function": "total_variation_rate", "signal": "u", "window": WINDOW},
        "hf_u": {"function": "high_frequency_share", "signal": "u", "window": WINDOW,
                 "cutoff": CUTOFF},
    },
    "results": {"compare": [["FSMC", "SMC"]]},
}
