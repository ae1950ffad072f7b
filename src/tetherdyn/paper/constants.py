"""The paper's numbers that several parts of the reproduction use: the Courant number of its
step, the Fig. 2 set-up, the coarse grid of ``--quick``, the phases its statements name.
"""

from __future__ import annotations

from collections.abc import Callable

HOUR = 3600.0
#: Fig. 2: the paper's dt/dx (as printed) and the factor of each on the paper's 0.0365 s.
FIG2_STEPS = (("0.998", 1.0), ("0.499", 0.5), ("0.200", 0.2))
#: Fig. 2 output interval: 10 steps of 0.0365 s (a whole number of steps of each dt).
FIG2_INTERVAL = 0.365
#: Fig. 2 duration: 10080 output intervals (about one hour).
FIG2_DURATION = 10080 * FIG2_INTERVAL
#: Grid of ``--quick`` for the deployment and retrieval (m).
QUICK_DX = 1000.0
TABLE2_DURATION = 12 * HOUR
QUICK_TABLE2_DURATION = 3 * HOUR
#: "early" in the paper's statements: the first 2 h; "final phase": the last 5 h of 20 h.
EARLY = 2 * HOUR
FINAL_PHASE = 15 * HOUR

Log = Callable[[str], None]
