"""impc-bench: a MuJoCo benchmark of IMPC, TDC and TSMC (Wang et al., IEEE TCST 2022)."""

__version__ = "0.1.0"
