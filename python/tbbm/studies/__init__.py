"""Studies built on runs: the compression test's driver and calibration, Table 4, accuracy against cost."""
