"""The domain rules every layer shares: Monte Carlo draws of the manufacturing errors, the
failure rule, Clopper-Pearson bounds, errors and limits read back from an assembly, the
evaluation of traced disks. Imports only the engine (and support).
"""
