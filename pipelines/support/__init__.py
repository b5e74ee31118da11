"""Helpers with no domain: JSON nulls, progress, output files written whole, the HTML page.
"""
