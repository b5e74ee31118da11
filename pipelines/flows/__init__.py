"""Pipelines of jobs and views in sequence (the nightly): above the views, below the commands.
"""
