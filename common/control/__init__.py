"""The paper's control math: LIPM (Eq. 10), preview gains, leader/follower DMPC, gait, metrics.

Pure functions and small classes over numpy arrays; no I/O.
"""
