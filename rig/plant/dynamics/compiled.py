"""How the plant's kernels are compiled.

They allocate nothing and only index the arrays they are given, so they are compiled without numba's
reference counting: its pruning keeps the counts around every call that may raise (a division by zero), which
in a kernel split into functions would double the step's time. `advance`, which allocates, keeps them.
"""

from cranehil.model.cylinder import quadrangle_length
from cranehil.runtime.jit import njit

kernel = njit(cache=True, _nrt=False)
quadrangle_length_kernel = kernel(quadrangle_length)
