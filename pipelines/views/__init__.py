"""What a person reads: report pages, plots, control charts, diagnoses, tables and exports.

Views read lake runs (and may call the jobs' readers); no job imports a view.
"""
