"""The TOML configuration: every section declared once (``sections``), loaded and merged
with the command line (``config``).
"""
