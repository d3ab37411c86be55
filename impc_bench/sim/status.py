"""Per-step status codes a controller reports and timeseries.csv records (column ``status``)."""

STATUS_OK = 0
STATUS_FALLBACK = 1  # the solver failed or did not converge: previous torque held (delta u = 0)
