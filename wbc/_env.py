"""Process environment that must be set before NumPy, SciPy and MuJoCo load."""

import os

# Offscreen rendering on machines without a display: MuJoCo reads MUJOCO_GL
# when it is first imported, so this must come before any mujoco import.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

# The control loop works on matrices of size 6 to 50: multi-threaded BLAS only
# adds overhead there, and NumPy's and SciPy's OpenBLAS each keep their own
# pool of spinning threads. Two controllers on two cores then ran 6x slower
# than one. Single-threaded unless the user chose otherwise (this only takes
# effect when wbc is imported before numpy/scipy).
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
