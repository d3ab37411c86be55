"""The bottom layer: paths of the project and atomic, JSON-safe file writing. Imports nothing of impc_bench."""
