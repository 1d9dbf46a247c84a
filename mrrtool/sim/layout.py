"""The layout of the arrays the integrator kernel (``kernel.py``) reads, importable without numba:
the plant parameter columns (one row per joint), the fault codes and the rows of the run's memory."""

# plant parameter columns; B..FTAU for q' > 0, BN..FTAUN for q' < 0
(GAMMA, IM, TLIM, B, FC, FS, FTAU, G1, G2, P0, P1, K, D, MASS, KH, DH, BN, FCN, FSN, FTAUN) = range(20)
NPP = 20
# fault codes
F_NONE, F_FREE, F_RAMP, F_SAT = 0, 1, 2, 3
# rows of ``kernel.simulate_kernel``'s ``mem``: the state a run carries from one sample to the next
# besides the plant's and the controllers'
MEMORY_ROWS = 8
