"""Work that reads and writes lake runs: evaluate, sample, ingest, optimize, sensitivity,
reliability, eol, the loaded Monte Carlo; callable without the CLI.
"""
