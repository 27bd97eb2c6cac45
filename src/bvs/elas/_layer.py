"""numba's threading layer, chosen before any parallel ELAS kernel can run.

Every ELAS module with ``parallel=True`` kernels imports this first, so that
:func:`bvs.elas.threads.choose_layer` (TBB when installed) runs whichever ELAS module a
program imports first; importing :mod:`bvs.elas` itself loads no numba.
"""

from . import threads

threads.choose_layer()
