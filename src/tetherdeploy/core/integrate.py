"""Integrate an ODE with Hairer's DOP853 in one loop compiled by Numba.

The whole adaptive loop (stages, error norm, step-size control, dense output at the
requested times, slack-event counting) runs in compiled code, so a 100-s run of a
stiff-ish elastic tether (axial frequency about 114 rad/s) at ``rtol = atol = 1e-10``
costs milliseconds instead of the seconds that ``scipy.integrate.solve_ivp`` spends in
per-step Python. The method, the error norm, the step-size control, the initial-step
heuristic and the dense output mirror ``scipy.integrate._ivp.rk.DOP853`` line by line
(coefficients copied from ``scipy.integrate._ivp.dop853_coefficients``), so the step
sequence agrees with scipy's to rounding and the step counts match.

Model interface
---------------
A model supplies two functions compiled with ``@numba.njit(cache=True)``, both on
C-contiguous float64 arrays::

    def rhs(t, y, params, table, dydt) -> None      # writes y'(t) into dydt
    def monitor(t, y, params, table) -> float       # e.g. cable stretch L - l, m

``params`` is a 1-D array of scalars, ``table`` a 2-D array of tabulated inputs (the
reel program). A step where ``monitor`` goes from ``> 0`` to ``<= 0`` counts as one
event (a slack event for ``L - l``); the first is located by bisection on the dense
output. Pass :func:`no_monitor` when nothing is to be counted.

Compiling and caching (measured, Numba 0.68)
--------------------------------------------
Passing a jitted function to a jitted function is where ``cache=True`` breaks:

* As a *dispatcher-typed* argument (a plain ``@njit(cache=True)`` loop called with
  ``rhs``) the type key holds the dispatcher's identity in this process: every new
  process misses the cache, recompiles the loop (about 6 s) and writes one more
  ``.nbc`` file. A cached ``@njit`` wrapper in the model module that passes ``rhs`` on
  is refused ("uses dynamic globals"); a factory closing over ``rhs`` misses as well
  (closure variables are hashed into the key, and a dispatcher pickles with a
  per-process uuid).

Two patterns do work, and :func:`integrate` uses both:

1. *Specialised kernel* (default). On first use of a pair ``(rhs, monitor)``,
   :func:`integrate` makes a copy of a small template whose globals ``rhs`` and
   ``monitor`` are the model's, so they are statically bound and inlined, and compiles
   it with Numba's disk cache under a key extended by the model's module, name and
   the SHA-256 of its source file and of this file. A second process loads it from
   disk; editing the model file or this file recompiles it; models never collide.
   The copy's global ``N_STATE`` is the number of states
   (``y0.size``; :func:`compile_kernel` takes it as ``n_states``), so the loops over
   the states have a constant trip count that LLVM unrolls (100-s elastic baseline:
   4.4 ms integrating instead of 5.7 ms, trajectories bit-identical); it is part of
   the key too. Cost: one compile per model, state size and machine.
2. *Shared kernel* :func:`dop853` (``specialise=False``, and the fallback for
   functions without a source file): compiled once for all models for the fixed
   signatures :data:`RHS_SIGNATURE` and :data:`MONITOR_SIGNATURE`, taking ``rhs`` and
   ``monitor`` as first-class function pointers (``numba.types.FunctionType``). Its
   cache holds nothing of any model, so it never goes stale; the price is an indirect
   call per evaluation and about 0.1 ms per call to resolve the pointers.

What a model author must do: decorate ``rhs`` and ``monitor`` with
``@numba.njit(cache=True)`` (no signature needed) at module level of an importable
file, with exactly the argument lists above (``rhs`` returns nothing, ``monitor`` a
float), and call :func:`integrate` from Python. Nothing else: no factory, no
registration. Use ``error_model="numpy"`` in the decorator if a division by zero
should give a non-finite state (status 3) rather than a ``ZeroDivisionError``;
exceptions raised in the model propagate out of :func:`integrate`. As everywhere in
Numba, a change in a module that ``rhs`` calls into, other than its own file, is not
detected by the caches: clear ``__pycache__/*.nb[ic]`` after such edits.

Where the cache lives: every kernel, the specialised ones included (a specialised
kernel is a copy of the template's code object, cached under the template's file; no
source file is generated), goes to Numba's cache directory, which
:mod:`tetherdeploy.compile_cache` points at a per-user, per-version folder.
:func:`compile_kernel` compiles (or loads) the kernel of a model ahead of a timed run.

Measured with ``benchmarks/bench_integrate.py --cache`` (2-core machine shared with
other jobs, so +-30 %): the first call of a model in a fresh install compiles for
about 6 s (specialised kernel; about 4 s for each further model, 5 to 6 s for the
shared kernel); in every later process the first call costs 0.3 to 0.5 s (loading
from the disk cache), after about 1.5 s of importing Python, NumPy, SciPy and Numba.

References
----------
.. [1] E. Hairer, S. P. Norsett, G. Wanner, "Solving Ordinary Differential Equations I:
       Nonstiff Problems", 2nd ed., Springer, 1993, Sec. II.4 (initial step), II.5
       (DOP853 and its dense output), II.10 (DETEST problems).
.. [2] scipy.integrate._ivp.rk.DOP853 and common.select_initial_step, SciPy 1.17.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import math
import types as pytypes

import numba
import numpy as np
from numba import types
from numba.core.caching import FunctionCache, IndexDataCacheFile

from tetherdeploy.core import background

__all__ = [
    "MONITOR_SIGNATURE",
    "RHS_SIGNATURE",
    "SPECIALISED_SIGNATURE",
    "STATUS_MESSAGES",
    "compile_kernel",
    "dop853",  # noqa: F822 (built on first access by __getattr__)
    "integrate",
    "integrate_scipy",
    "no_monitor",
]

# ---------------------------------------------------------------------------------
# Tableau of DOP853, copied verbatim from scipy.integrate._ivp.dop853_coefficients
# (SciPy 1.17.1, itself from Hairer's dop853.f). Module-level arrays are frozen into
# the compiled code as constants.
# ---------------------------------------------------------------------------------
N_STAGES = 12
N_STAGES_EXTENDED = 16
INTERPOLATOR_POWER = 7

C = np.array([0.0,
              0.526001519587677318785587544488e-01,
              0.789002279381515978178381316732e-01,
              0.118350341907227396726757197510,
              0.281649658092772603273242802490,
              0.333333333333333333333333333333,
              0.25,
              0.307692307692307692307692307692,
              0.651282051282051282051282051282,
              0.6,
              0.857142857142857142857142857142,
              1.0,
              1.0,
              0.1,
              0.2,
              0.777777777777777777777777777778])

A = np.zeros((N_STAGES_EXTENDED, N_STAGES_EXTENDED))
A[1, 0] = 5.26001519587677318785587544488e-2

A[2, 0] = 1.97250569845378994544595329183e-2
A[2, 1] = 5.91751709536136983633785987549e-2

A[3, 0] = 2.95875854768068491816892993775e-2
A[3, 2] = 8.87627564304205475450678981324e-2

A[4, 0] = 2.41365134159266685502369798665e-1
A[4, 2] = -8.84549479328286085344864962717e-1
A[4, 3] = 9.24834003261792003115737966543e-1

A[5, 0] = 3.7037037037037037037037037037e-2
A[5, 3] = 1.70828608729473871279604482173e-1
A[5, 4] = 1.25467687566822425016691814123e-1

A[6, 0] = 3.7109375e-2
A[6, 3] = 1.70252211019544039314978060272e-1
A[6, 4] = 6.02165389804559606850219397283e-2
A[6, 5] = -1.7578125e-2

A[7, 0] = 3.70920001185047927108779319836e-2
A[7, 3] = 1.70383925712239993810214054705e-1
A[7, 4] = 1.07262030446373284651809199168e-1
A[7, 5] = -1.53194377486244017527936158236e-2
A[7, 6] = 8.27378916381402288758473766002e-3

A[8, 0] = 6.24110958716075717114429577812e-1
A[8, 3] = -3.36089262944694129406857109825
A[8, 4] = -8.68219346841726006818189891453e-1
A[8, 5] = 2.75920996994467083049415600797e1
A[8, 6] = 2.01540675504778934086186788979e1
A[8, 7] = -4.34898841810699588477366255144e1

A[9, 0] = 4.77662536438264365890433908527e-1
A[9, 3] = -2.48811461997166764192642586468
A[9, 4] = -5.90290826836842996371446475743e-1
A[9, 5] = 2.12300514481811942347288949897e1
A[9, 6] = 1.52792336328824235832596922938e1
A[9, 7] = -3.32882109689848629194453265587e1
A[9, 8] = -2.03312017085086261358222928593e-2

A[10, 0] = -9.3714243008598732571704021658e-1
A[10, 3] = 5.18637242884406370830023853209
A[10, 4] = 1.09143734899672957818500254654
A[10, 5] = -8.14978701074692612513997267357
A[10, 6] = -1.85200656599969598641566180701e1
A[10, 7] = 2.27394870993505042818970056734e1
A[10, 8] = 2.49360555267965238987089396762
A[10, 9] = -3.0467644718982195003823669022

A[11, 0] = 2.27331014751653820792359768449
A[11, 3] = -1.05344954667372501984066689879e1
A[11, 4] = -2.00087205822486249909675718444
A[11, 5] = -1.79589318631187989172765950534e1
A[11, 6] = 2.79488845294199600508499808837e1
A[11, 7] = -2.85899827713502369474065508674
A[11, 8] = -8.87285693353062954433549289258
A[11, 9] = 1.23605671757943030647266201528e1
A[11, 10] = 6.43392746015763530355970484046e-1

A[12, 0] = 5.42937341165687622380535766363e-2
A[12, 5] = 4.45031289275240888144113950566
A[12, 6] = 1.89151789931450038304281599044
A[12, 7] = -5.8012039600105847814672114227
A[12, 8] = 3.1116436695781989440891606237e-1
A[12, 9] = -1.52160949662516078556178806805e-1
A[12, 10] = 2.01365400804030348374776537501e-1
A[12, 11] = 4.47106157277725905176885569043e-2

A[13, 0] = 5.61675022830479523392909219681e-2
A[13, 6] = 2.53500210216624811088794765333e-1
A[13, 7] = -2.46239037470802489917441475441e-1
A[13, 8] = -1.24191423263816360469010140626e-1
A[13, 9] = 1.5329179827876569731206322685e-1
A[13, 10] = 8.20105229563468988491666602057e-3
A[13, 11] = 7.56789766054569976138603589584e-3
A[13, 12] = -8.298e-3

A[14, 0] = 3.18346481635021405060768473261e-2
A[14, 5] = 2.83009096723667755288322961402e-2
A[14, 6] = 5.35419883074385676223797384372e-2
A[14, 7] = -5.49237485713909884646569340306e-2
A[14, 10] = -1.08347328697249322858509316994e-4
A[14, 11] = 3.82571090835658412954920192323e-4
A[14, 12] = -3.40465008687404560802977114492e-4
A[14, 13] = 1.41312443674632500278074618366e-1

A[15, 0] = -4.28896301583791923408573538692e-1
A[15, 5] = -4.69762141536116384314449447206
A[15, 6] = 7.68342119606259904184240953878
A[15, 7] = 4.06898981839711007970213554331
A[15, 8] = 3.56727187455281109270669543021e-1
A[15, 12] = -1.39902416515901462129418009734e-3
A[15, 13] = 2.9475147891527723389556272149
A[15, 14] = -9.15095847217987001081870187138


B = A[N_STAGES, :N_STAGES]

E3 = np.zeros(N_STAGES + 1)
E3[:-1] = B.copy()
E3[0] -= 0.244094488188976377952755905512
E3[8] -= 0.733846688281611857341361741547
E3[11] -= 0.220588235294117647058823529412e-1

E5 = np.zeros(N_STAGES + 1)
E5[0] = 0.1312004499419488073250102996e-1
E5[5] = -0.1225156446376204440720569753e+1
E5[6] = -0.4957589496572501915214079952
E5[7] = 0.1664377182454986536961530415e+1
E5[8] = -0.3503288487499736816886487290
E5[9] = 0.3341791187130174790297318841
E5[10] = 0.8192320648511571246570742613e-1
E5[11] = -0.2235530786388629525884427845e-1

# First 3 coefficients are computed separately.
D = np.zeros((INTERPOLATOR_POWER - 3, N_STAGES_EXTENDED))
D[0, 0] = -0.84289382761090128651353491142e+1
D[0, 5] = 0.56671495351937776962531783590
D[0, 6] = -0.30689499459498916912797304727e+1
D[0, 7] = 0.23846676565120698287728149680e+1
D[0, 8] = 0.21170345824450282767155149946e+1
D[0, 9] = -0.87139158377797299206789907490
D[0, 10] = 0.22404374302607882758541771650e+1
D[0, 11] = 0.63157877876946881815570249290
D[0, 12] = -0.88990336451333310820698117400e-1
D[0, 13] = 0.18148505520854727256656404962e+2
D[0, 14] = -0.91946323924783554000451984436e+1
D[0, 15] = -0.44360363875948939664310572000e+1

D[1, 0] = 0.10427508642579134603413151009e+2
D[1, 5] = 0.24228349177525818288430175319e+3
D[1, 6] = 0.16520045171727028198505394887e+3
D[1, 7] = -0.37454675472269020279518312152e+3
D[1, 8] = -0.22113666853125306036270938578e+2
D[1, 9] = 0.77334326684722638389603898808e+1
D[1, 10] = -0.30674084731089398182061213626e+2
D[1, 11] = -0.93321305264302278729567221706e+1
D[1, 12] = 0.15697238121770843886131091075e+2
D[1, 13] = -0.31139403219565177677282850411e+2
D[1, 14] = -0.93529243588444783865713862664e+1
D[1, 15] = 0.35816841486394083752465898540e+2

D[2, 0] = 0.19985053242002433820987653617e+2
D[2, 5] = -0.38703730874935176555105901742e+3
D[2, 6] = -0.18917813819516756882830838328e+3
D[2, 7] = 0.52780815920542364900561016686e+3
D[2, 8] = -0.11573902539959630126141871134e+2
D[2, 9] = 0.68812326946963000169666922661e+1
D[2, 10] = -0.10006050966910838403183860980e+1
D[2, 11] = 0.77771377980534432092869265740
D[2, 12] = -0.27782057523535084065932004339e+1
D[2, 13] = -0.60196695231264120758267380846e+2
D[2, 14] = 0.84320405506677161018159903784e+2
D[2, 15] = 0.11992291136182789328035130030e+2

D[3, 0] = -0.25693933462703749003312586129e+2
D[3, 5] = -0.15418974869023643374053993627e+3
D[3, 6] = -0.23152937917604549567536039109e+3
D[3, 7] = 0.35763911791061412378285349910e+3
D[3, 8] = 0.93405324183624310003907691704e+2
D[3, 9] = -0.37458323136451633156875139351e+2
D[3, 10] = 0.10409964950896230045147246184e+3
D[3, 11] = 0.29840293426660503123344363579e+2
D[3, 12] = -0.43533456590011143754432175058e+2
D[3, 13] = 0.96324553959188282948394950600e+2
D[3, 14] = -0.39177261675615439165231486172e+2
D[3, 15] = -0.14972683625798562581422125276e+3

# ---------------------------------------------------------------------------------
# Step-size control of scipy's RungeKutta base class.
# ---------------------------------------------------------------------------------
SAFETY = 0.9  # multiplies the asymptotic step-size estimate
MIN_FACTOR = 0.2  # largest decrease of the step size in one rejection
MAX_FACTOR = 10.0  # largest increase of the step size after one accepted step
ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)
RTOL_MIN = 100.0 * np.finfo(np.float64).eps  # scipy raises smaller rtol to this

STATUS_SUCCESS = 0
STATUS_MAX_STEPS = 1
STATUS_STEP_UNDERFLOW = 2
STATUS_NONFINITE = 3

STATUS_MESSAGES = {
    STATUS_SUCCESS: "The integration reached the last time of t_eval.",
    STATUS_MAX_STEPS: "The integration took max_steps steps before reaching the end; "
    "raise max_steps or loosen rtol and atol.",
    STATUS_STEP_UNDERFLOW: "The step size fell below 10 ulps of the time: the solution is "
    "singular or too stiff for DOP853 at these tolerances.",
    STATUS_NONFINITE: "The state or its derivative became NaN or infinite: the model left "
    "its domain (check the parameters and the initial state).",
}
"""Sentence for each status code returned by :func:`integrate`."""


# ---------------------------------------------------------------------------------
# Signatures. Fixed, so that dop853 is compiled once and cached for every model.
# ---------------------------------------------------------------------------------
_f64 = types.float64
_vec = types.Array(_f64, 1, "C")
_mat = types.Array(_f64, 2, "C")

RHS_SIGNATURE = types.void(_f64, _vec, _vec, _mat, _vec)
"""``rhs(t, y, params, table, dydt) -> None``: t in s, y the state, dydt written in place."""

MONITOR_SIGNATURE = _f64(_f64, _vec, _vec, _mat)
"""``monitor(t, y, params, table) -> float``: an event is a change from > 0 to <= 0."""

_KERNEL_SIGNATURE = types.Tuple((_mat, types.int64, types.int64, types.int64, types.int64, _f64))(
    types.FunctionType(RHS_SIGNATURE),
    types.FunctionType(MONITOR_SIGNATURE),
    _f64,
    _vec,
    _vec,
    _vec,
    _mat,
    _f64,
    _f64,
    _f64,
    _f64,
    types.int64,
)

_jit = numba.njit(cache=True, nogil=True)
# Helpers that call rhs or monitor are inlined at Numba IR level into the kernel, so
# that in a specialised kernel the model functions stay statically bound globals: a
# separately compiled helper taking a dispatcher argument cannot be cached.
_jit_inline = numba.njit(inline="always")


@numba.njit(cache=True)
def no_monitor(t, y, params, table):
    """Return 1.0 whatever the state: a monitor that never signals an event."""
    return 1.0


@_jit
def _all_finite(x):
    """Return True if every entry of ``x`` is finite."""
    for i in range(x.size):
        if not np.isfinite(x[i]):
            return False
    return True


@_jit_inline
def _rk_step(rhs, n, t, y, h, params, table, K, y_stage, y_new):
    """Fill stages 1..12 of K and ``y_new``; K[0] must hold f(t, y) (scipy ``rk_step``).

    Unrolled from the tableau, each sum in the order of scipy's loop with the zero
    coefficients left out (a skipped term adds +0.0 to a sum that starts at +0.0, which
    changes no bit), except in the sum of ``y_new``, which keeps all 12 terms so that a
    non-finite stage makes ``y_new`` non-finite and the trial is rejected, as in scipy.
    ``n`` is ``y.size``, a compile-time constant in a specialised kernel (the loops
    over the states then unroll).
    """
    for i in range(n):
        y_stage[i] = y[i] + (0.0 + A[1, 0] * K[0, i]) * h
    rhs(t + C[1] * h, y_stage, params, table, K[1])
    for i in range(n):
        y_stage[i] = y[i] + (0.0 + A[2, 0] * K[0, i] + A[2, 1] * K[1, i]) * h
    rhs(t + C[2] * h, y_stage, params, table, K[2])
    for i in range(n):
        y_stage[i] = y[i] + (0.0 + A[3, 0] * K[0, i] + A[3, 2] * K[2, i]) * h
    rhs(t + C[3] * h, y_stage, params, table, K[3])
    for i in range(n):
        y_stage[i] = y[i] + (0.0 + A[4, 0] * K[0, i] + A[4, 2] * K[2, i] + A[4, 3] * K[3, i]) * h
    rhs(t + C[4] * h, y_stage, params, table, K[4])
    for i in range(n):
        y_stage[i] = y[i] + (0.0 + A[5, 0] * K[0, i] + A[5, 3] * K[3, i] + A[5, 4] * K[4, i]) * h
    rhs(t + C[5] * h, y_stage, params, table, K[5])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[6, 0] * K[0, i] + A[6, 3] * K[3, i] + A[6, 4] * K[4, i] + A[6, 5] * K[5, i]
        ) * h
    rhs(t + C[6] * h, y_stage, params, table, K[6])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[7, 0] * K[0, i] + A[7, 3] * K[3, i] + A[7, 4] * K[4, i] + A[7, 5] * K[5, i]
            + A[7, 6] * K[6, i]
        ) * h
    rhs(t + C[7] * h, y_stage, params, table, K[7])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[8, 0] * K[0, i] + A[8, 3] * K[3, i] + A[8, 4] * K[4, i] + A[8, 5] * K[5, i]
            + A[8, 6] * K[6, i] + A[8, 7] * K[7, i]
        ) * h
    rhs(t + C[8] * h, y_stage, params, table, K[8])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[9, 0] * K[0, i] + A[9, 3] * K[3, i] + A[9, 4] * K[4, i] + A[9, 5] * K[5, i]
            + A[9, 6] * K[6, i] + A[9, 7] * K[7, i] + A[9, 8] * K[8, i]
        ) * h
    rhs(t + C[9] * h, y_stage, params, table, K[9])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[10, 0] * K[0, i] + A[10, 3] * K[3, i] + A[10, 4] * K[4, i] + A[10, 5] * K[5, i]
            + A[10, 6] * K[6, i] + A[10, 7] * K[7, i] + A[10, 8] * K[8, i] + A[10, 9] * K[9, i]
        ) * h
    rhs(t + C[10] * h, y_stage, params, table, K[10])
    for i in range(n):
        y_stage[i] = y[i] + (
            0.0 + A[11, 0] * K[0, i] + A[11, 3] * K[3, i] + A[11, 4] * K[4, i] + A[11, 5] * K[5, i]
            + A[11, 6] * K[6, i] + A[11, 7] * K[7, i] + A[11, 8] * K[8, i] + A[11, 9] * K[9, i]
            + A[11, 10] * K[10, i]
        ) * h
    rhs(t + C[11] * h, y_stage, params, table, K[11])
    for i in range(n):
        y_new[i] = y[i] + (
            0.0 + A[12, 0] * K[0, i] + A[12, 1] * K[1, i] + A[12, 2] * K[2, i] + A[12, 3] * K[3, i]
            + A[12, 4] * K[4, i] + A[12, 5] * K[5, i] + A[12, 6] * K[6, i] + A[12, 7] * K[7, i]
            + A[12, 8] * K[8, i] + A[12, 9] * K[9, i] + A[12, 10] * K[10, i] + A[12, 11] * K[11, i]
        ) * h
    rhs(t + h, y_new, params, table, K[12])


@_jit_inline
def _error_norm(n, K, y, y_new, h, rtol, atol):
    """Return the scaled error of the step, < 1 to accept (scipy ``_estimate_error_norm``).

    The 5th-order estimate is damped by the 3rd-order one as in Hairer's dop853.f; the
    scale is ``atol + rtol max(|y|, |y_new|)`` per component. Unrolled as
    :func:`_rk_step`, keeping the zero-weighted term of K[12] so that a non-finite
    derivative at the step end gives a non-finite norm (the trial is rejected).
    ``n`` is ``y.size``.
    """
    e5_sq = 0.0
    e3_sq = 0.0
    for i in range(n):
        scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        e5 = (
            0.0 + E5[0] * K[0, i] + E5[5] * K[5, i] + E5[6] * K[6, i] + E5[7] * K[7, i]
            + E5[8] * K[8, i] + E5[9] * K[9, i] + E5[10] * K[10, i] + E5[11] * K[11, i]
            + E5[12] * K[12, i]
        ) / scale
        e3 = (
            0.0 + E3[0] * K[0, i] + E3[5] * K[5, i] + E3[6] * K[6, i] + E3[7] * K[7, i]
            + E3[8] * K[8, i] + E3[9] * K[9, i] + E3[10] * K[10, i] + E3[11] * K[11, i]
            + E3[12] * K[12, i]
        ) / scale
        e5_sq += e5 * e5
        e3_sq += e3 * e3
    # scipy squares np.linalg.norm, sqrt(sum of squares): the same two roundings here.
    e5_norm = math.sqrt(e5_sq)
    e3_norm = math.sqrt(e3_sq)
    e5_sq = e5_norm * e5_norm
    e3_sq = e3_norm * e3_norm
    if e5_sq == 0.0 and e3_sq == 0.0:
        return 0.0
    denominator = e5_sq + 0.01 * e3_sq
    return abs(h) * e5_sq / math.sqrt(denominator * n)


@_jit_inline
def _dense_coefficients(rhs, n, t_old, y_old, y_new, h, params, table, K, y_stage, F):
    """Compute the 3 extra stages and the 7 rows F of the interpolant of the last step.

    Mirrors scipy ``DOP853._dense_output_impl``; K[0] holds f(t_old) and K[12]
    f(t_old + h). Unrolled as :func:`_rk_step`; ``n`` is ``y_old.size``.
    """
    for i in range(n):
        y_stage[i] = y_old[i] + (
            0.0 + A[13, 0] * K[0, i] + A[13, 6] * K[6, i] + A[13, 7] * K[7, i] + A[13, 8] * K[8, i]
            + A[13, 9] * K[9, i] + A[13, 10] * K[10, i] + A[13, 11] * K[11, i]
            + A[13, 12] * K[12, i]
        ) * h
    rhs(t_old + C[13] * h, y_stage, params, table, K[13])
    for i in range(n):
        y_stage[i] = y_old[i] + (
            0.0 + A[14, 0] * K[0, i] + A[14, 5] * K[5, i] + A[14, 6] * K[6, i] + A[14, 7] * K[7, i]
            + A[14, 10] * K[10, i] + A[14, 11] * K[11, i] + A[14, 12] * K[12, i]
            + A[14, 13] * K[13, i]
        ) * h
    rhs(t_old + C[14] * h, y_stage, params, table, K[14])
    for i in range(n):
        y_stage[i] = y_old[i] + (
            0.0 + A[15, 0] * K[0, i] + A[15, 5] * K[5, i] + A[15, 6] * K[6, i] + A[15, 7] * K[7, i]
            + A[15, 8] * K[8, i] + A[15, 12] * K[12, i] + A[15, 13] * K[13, i]
            + A[15, 14] * K[14, i]
        ) * h
    rhs(t_old + C[15] * h, y_stage, params, table, K[15])
    for i in range(n):
        delta = y_new[i] - y_old[i]
        F[0, i] = delta
        F[1, i] = h * K[0, i] - delta
        F[2, i] = 2.0 * delta - h * (K[12, i] + K[0, i])
        F[3, i] = h * (
            0.0 + D[0, 0] * K[0, i] + D[0, 5] * K[5, i] + D[0, 6] * K[6, i] + D[0, 7] * K[7, i]
            + D[0, 8] * K[8, i] + D[0, 9] * K[9, i] + D[0, 10] * K[10, i] + D[0, 11] * K[11, i]
            + D[0, 12] * K[12, i] + D[0, 13] * K[13, i] + D[0, 14] * K[14, i] + D[0, 15] * K[15, i]
        )
        F[4, i] = h * (
            0.0 + D[1, 0] * K[0, i] + D[1, 5] * K[5, i] + D[1, 6] * K[6, i] + D[1, 7] * K[7, i]
            + D[1, 8] * K[8, i] + D[1, 9] * K[9, i] + D[1, 10] * K[10, i] + D[1, 11] * K[11, i]
            + D[1, 12] * K[12, i] + D[1, 13] * K[13, i] + D[1, 14] * K[14, i] + D[1, 15] * K[15, i]
        )
        F[5, i] = h * (
            0.0 + D[2, 0] * K[0, i] + D[2, 5] * K[5, i] + D[2, 6] * K[6, i] + D[2, 7] * K[7, i]
            + D[2, 8] * K[8, i] + D[2, 9] * K[9, i] + D[2, 10] * K[10, i] + D[2, 11] * K[11, i]
            + D[2, 12] * K[12, i] + D[2, 13] * K[13, i] + D[2, 14] * K[14, i] + D[2, 15] * K[15, i]
        )
        F[6, i] = h * (
            0.0 + D[3, 0] * K[0, i] + D[3, 5] * K[5, i] + D[3, 6] * K[6, i] + D[3, 7] * K[7, i]
            + D[3, 8] * K[8, i] + D[3, 9] * K[9, i] + D[3, 10] * K[10, i] + D[3, 11] * K[11, i]
            + D[3, 12] * K[12, i] + D[3, 13] * K[13, i] + D[3, 14] * K[14, i] + D[3, 15] * K[15, i]
        )


@_jit_inline
def _dense_eval(n, t, t_old, h, y_old, F, out):
    """Evaluate the interpolant at ``t`` into ``out`` (scipy ``Dop853DenseOutput``).

    A Horner-like scheme in x and 1 - x over the rows of F, last row first; ``n`` is
    ``y_old.size``.
    """
    x = (t - t_old) / h
    for i in range(n):
        acc = (0.0 + F[6, i]) * x
        acc = (acc + F[5, i]) * (1.0 - x)
        acc = (acc + F[4, i]) * x
        acc = (acc + F[3, i]) * (1.0 - x)
        acc = (acc + F[2, i]) * x
        acc = (acc + F[1, i]) * (1.0 - x)
        acc = (acc + F[0, i]) * x
        out[i] = acc + y_old[i]


@_jit
def _rms_scaled(x, scale):
    """Return the RMS norm of ``x / scale``."""
    acc = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        acc += v * v
    return math.sqrt(acc) / math.sqrt(x.size)


@_jit_inline
def _select_initial_step(rhs, t0, y0, f0, t_end, max_step, rtol, atol, params, table, y1, f1):
    """Return the first step size, s (scipy ``select_initial_step``, Hairer II.4).

    Costs one evaluation of ``rhs``.
    """
    n = y0.size
    interval = abs(t_end - t0)
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y0[i]) * rtol
    d0 = _rms_scaled(y0, scale)
    d1 = _rms_scaled(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)  # never evaluate beyond t_end
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    rhs(t0 + h0, y1, params, table, f1)
    for i in range(n):
        f1[i] -= f0[i]
    d2 = _rms_scaled(f1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (-ERROR_EXPONENT)
    return min(100.0 * h0, h1, interval, max_step)


@_jit_inline
def _locate_event(monitor, n, t_old, t_new, h, y_old, F, params, table, buffer):
    """Return the first time in (t_old, t_new] where ``monitor`` is <= 0, s.

    Bisection on the dense output down to adjacent floats; assumes monitor > 0 at
    t_old and <= 0 at t_new.
    """
    lo = t_old
    hi = t_new
    # Halving reaches adjacent floats in about 60 passes, 1100 even for a bracket
    # starting at 0 (down through the subnormals).
    for _ in range(1100):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        _dense_eval(n, mid, t_old, h, y_old, F, buffer)
        if monitor(mid, buffer, params, table) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


def _dop853_impl(
    rhs, monitor, t0, y0, t_eval, params, table, rtol, atol, max_step, first_step, max_steps
):
    """Integrate ``y' = rhs(t, y)`` with DOP853: the compiled kernel of :func:`integrate`.

    Same arguments and result as :func:`integrate`, all required and already of the
    exact types: ``t0``, ``rtol``, ``atol``, ``max_step``, ``first_step`` float64;
    ``y0``, ``t_eval``, ``params`` C-contiguous float64 vectors; ``table`` a
    C-contiguous float64 matrix; ``max_steps`` int64. No validation. Compiled once
    for these types (see the module docstring); reached as ``dop853`` after its first
    access, which compiles it or loads it from Numba's cache.
    """
    return _dop853_sized(
        rhs, monitor, y0.size, t0, y0, t_eval, params, table, rtol, atol, max_step,
        first_step, max_steps,
    )


@_jit_inline
def _dop853_sized(
    rhs, monitor, n, t0, y0, t_eval, params, table, rtol, atol, max_step, first_step,
    max_steps,
):
    """The loop of :func:`_dop853_impl` for ``n == y0.size`` states (inlined).

    A specialised kernel passes ``n`` as a compile-time constant, so that LLVM unrolls
    the loops over the states in the stages, the error norm and the dense output.
    """
    m = t_eval.size
    Y = np.full((m, n), np.nan)
    nsteps = 0
    nfev = 0
    n_events = 0
    t_first_event = np.nan
    if m == 0 or n == 0:
        return Y, nsteps, nfev, STATUS_SUCCESS, n_events, t_first_event
    t_end = t_eval[m - 1]
    rtol = max(rtol, RTOL_MIN)

    # K rows: 12 stages, the FSAL derivative at the step end, 3 stages of the interpolant.
    K = np.empty((N_STAGES_EXTENDED, n))
    F = np.empty((INTERPOLATOR_POWER, n))
    y = y0.copy()
    y_new = np.empty(n)
    y_stage = np.empty(n)
    f = np.empty(n)

    rhs(t0, y, params, table, f)
    nfev += 1
    if not (_all_finite(y) and _all_finite(f)):
        return Y, nsteps, nfev, STATUS_NONFINITE, n_events, t_first_event
    g = monitor(t0, y, params, table)

    i_eval = 0
    while i_eval < m and t_eval[i_eval] <= t0:
        Y[i_eval, :] = y
        i_eval += 1

    t = t0
    status = STATUS_SUCCESS
    if t >= t_end:
        return Y, nsteps, nfev, status, n_events, t_first_event
    if first_step > 0.0:
        h_abs = first_step
    else:
        h_abs = _select_initial_step(
            rhs, t0, y, f, t_end, max_step, rtol, atol, params, table, y_stage, y_new
        )
        nfev += 1

    while t < t_end:
        if nsteps >= max_steps:
            status = STATUS_MAX_STEPS
            break
        # One step of scipy's RungeKutta._step_impl, retried until accepted.
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        K[0, :] = f
        rejected = False
        accepted = False
        nonfinite = False
        h = 0.0
        t_new = t
        while True:
            if not h_abs >= min_step:  # also catches NaN
                break
            t_new = t + h_abs
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            _rk_step(rhs, n, t, y, h, params, table, K, y_stage, y_new)
            nfev += N_STAGES
            error_norm = _error_norm(n, K, y, y_new, h, rtol, atol)
            # A non-finite trial is rejected like a huge error (as in scipy, where a NaN
            # norm fails `< 1`), so a step that overflowed is retried shorter.
            finite = np.isfinite(error_norm) and _all_finite(y_new)
            if finite and error_norm < 1.0:
                if error_norm == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * error_norm**ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
                break
            if finite:
                h_abs *= max(MIN_FACTOR, SAFETY * error_norm**ERROR_EXPONENT)
            else:
                h_abs *= MIN_FACTOR
            rejected = True
            nonfinite = not finite
        if not accepted:
            status = STATUS_NONFINITE if nonfinite else STATUS_STEP_UNDERFLOW
            break
        nsteps += 1
        if not _all_finite(K[N_STAGES]):
            # The state is finite but its derivative is not: no later step can succeed.
            status = STATUS_NONFINITE
            break

        # Output at the t_eval points of (t, t_new]; the interpolant costs 3 more
        # evaluations and is built only when a point falls strictly inside the step.
        dense = False
        while i_eval < m and t_eval[i_eval] <= t_new:
            if t_eval[i_eval] == t_new:
                Y[i_eval, :] = y_new
            else:
                if not dense:
                    _dense_coefficients(rhs, n, t, y, y_new, h, params, table, K, y_stage, F)
                    nfev += 3
                    dense = True
                _dense_eval(n, t_eval[i_eval], t, h, y, F, Y[i_eval])
            i_eval += 1

        g_new = monitor(t_new, y_new, params, table)
        if g > 0.0 and g_new <= 0.0:
            n_events += 1
            if n_events == 1:
                if not dense:
                    _dense_coefficients(rhs, n, t, y, y_new, h, params, table, K, y_stage, F)
                    nfev += 3
                    dense = True
                t_first_event = _locate_event(
                    monitor, n, t, t_new, h, y, F, params, table, y_stage
                )
        g = g_new

        f[:] = K[N_STAGES]
        swap = y
        y = y_new
        y_new = swap
        t = t_new

    return Y, nsteps, nfev, status, n_events, t_first_event


@functools.cache
def _kernel():
    """Return the shared kernel, compiling it or loading it from Numba's cache once.

    Deferred to first use so that importing the package costs nothing when no
    integration is run.
    """
    return numba.njit(_KERNEL_SIGNATURE, cache=True, nogil=True)(_dop853_impl)


def __getattr__(name):
    """Build :data:`dop853` on first access (PEP 562)."""
    if name == "dop853":
        return _kernel()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ---------------------------------------------------------------------------------
# Kernels specialised per model: rhs and monitor inlined, cached under a key that
# names the model and hashes its source file and this one.
# ---------------------------------------------------------------------------------
_dop853_inline = numba.njit(inline="always")(_dop853_impl)


def _specialised_template(
    t0, y0, t_eval, params, table, rtol, atol, max_step, first_step, max_steps
):
    """Run the kernel on the ``rhs``, ``monitor`` and ``N_STATE`` globals of this copy.

    ``N_STATE`` is the number of states the copy is compiled for, a constant that LLVM
    folds into the loops over the states (unrolling them); -1 takes it from ``y0``.
    """
    if N_STATE < 0:  # noqa: F821 (a global of each specialised copy, see _specialise)
        n = y0.size
    else:
        n = N_STATE  # noqa: F821
        if y0.size != n:
            raise ValueError("y0 does not have the state size this kernel is compiled for")
    return _dop853_sized(
        rhs,  # noqa: F821
        monitor,  # noqa: F821
        n, t0, y0, t_eval, params, table, rtol, atol, max_step, first_step, max_steps,
    )


def _file_digest(path):
    """Return the SHA-256 of a file's bytes, or None when it cannot be read."""
    try:
        with open(path, "rb") as stream:
            return hashlib.sha256(stream.read()).hexdigest()
    except (OSError, TypeError):
        return None


def _source_digest(function, seen=None):
    """Return a digest of the files of ``function`` and every jitted function it can call.

    The walk follows the dispatchers among the globals of each function's module (the
    helpers a model imports, such as the reel-table lookup), so editing any of them
    invalidates the cached kernel instead of silently reusing the old code.
    """
    seen = set() if seen is None else seen
    try:
        path = inspect.getsourcefile(function.py_func)
    except TypeError:
        return None
    if path in seen:
        return ""
    seen.add(path)
    digest = _file_digest(path) if path else None
    if digest is None:
        return None
    parts = [digest]
    for value in function.py_func.__globals__.values():
        if isinstance(value, numba.core.registry.CPUDispatcher):
            sub = _source_digest(value, seen)
            if sub is None:
                return None
            parts.append(sub)
    return hashlib.sha256("".join(parts).encode()).hexdigest()


def _function_key(function):
    """Return (module, qualified name, source digest) of a jitted function, or None."""
    digest = _source_digest(function)
    if digest is None:
        return None
    return (function.py_func.__module__, function.py_func.__qualname__, digest)


class _KeyedDataFiles(IndexDataCacheFile):
    """Numba's index and data files, with each entry's data file named after its key.

    Numba numbers a new entry's data file after the entries it has just read from the
    index. Two processes compiling different kernels under one index at once (a Monte
    Carlo's workers, the background compile beside the command) then both take the same
    number, and the index maps one key to the other's machine code: a wrong kernel
    loaded without a word, or a crash. Named after the key, an entry's file only ever
    holds that key's code; a lost index update costs a recompile, never a wrong kernel.
    """

    def save(self, key, data):
        overloads = self._load_index()
        name = self._data_name_pattern.replace(
            "{number:d}", hashlib.sha256(repr(key).encode()).hexdigest()[:24])
        self._save_data(name, data)  # the code first: the index never names a missing file
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)


class _SpecialisedCache(FunctionCache):
    """Numba's disk cache, with the model's identity and sources added to the key.

    Each specialised kernel has a name of its own (the template's and a digest of its
    key), so its own index file and symbols. The extra key recompiles a kernel when the
    file of its ``rhs`` or ``monitor``, of any jitted function those can reach through
    their modules' globals, or this file, changes. Each entry's data file is named after
    its key (:class:`_KeyedDataFiles`), so processes compiling side by side cannot swap
    their kernels.
    """

    def __init__(self, py_func, model_key):
        super().__init__(py_func)
        self._model_key = model_key
        old = self._cache_file
        self._cache_file = _KeyedDataFiles(
            cache_path=old._cache_path,
            filename_base=old._index_name[:-len(".nbi")],
            source_stamp=old._source_stamp)

    def _index_key(self, sig, codegen):
        # "keyed-data": entries of caches written before the data files were named after
        # their keys (possibly swapped by a race) are never read.
        return (*super()._index_key(sig, codegen), self._model_key, "keyed-data")


#: The largest state vector compiled with its size as a constant. The massless models
#: (4 to 8 states) gain from the unrolled loops; a bead chain's size changes with its
#: number of segments (6 per node), and a kernel per size would cost a compile each for
#: no gain: larger states share one kernel of any size.
MAX_UNROLLED_STATES = 12


def _size_constant(n_states) -> int:
    """Return the kernel's ``N_STATE`` for ``n_states``: the size, or -1 (any size)."""
    if n_states is None or int(n_states) > MAX_UNROLLED_STATES:
        return -1
    return int(n_states)


def _specialise(rhs, monitor, n_states=None):
    """Return the kernel compiled for this ``rhs``, ``monitor`` and number of states, or None.

    ``n_states`` is a compile-time constant of the kernel (LLVM unrolls the loops over
    the states: about 1.4x faster on the 6 states of the elastic model); None compiles
    a kernel for any size. None (use the shared kernel) when either function has no
    source file to key its cache on, such as one defined interactively.
    """
    return _specialise_sized(rhs, monitor, _size_constant(n_states))


@functools.cache
def _specialise_sized(rhs, monitor, n_state):
    return specialise(_specialised_template, rhs, monitor, N_STATE=n_state)


def specialise(template, rhs, monitor, **constants):
    """Return a copy of ``template`` with ``rhs`` and ``monitor`` bound, compiled and cached.

    ``template`` is a plain Python function whose globals ``rhs`` and ``monitor`` name
    the model functions (it passes them to inlined helpers such as
    :func:`_dop853_inline`). The copy is compiled with ``nogil`` and Numba's disk cache
    under a key extended by the model's identity and the digests of the files of
    ``rhs``, ``monitor``, ``template`` and every jitted function the template's module
    reaches (see :class:`_SpecialisedCache`), so that a second process loads it and an
    edit of any of them recompiles it. ``constants`` (ints, such as ``N_STATE``, or
    jitted functions, keyed by their source as ``rhs``) are bound as further globals of
    the copy, frozen into its code, and added to the key.
    Returns None when a function has no source file to key the cache on (the caller
    then uses a route with function pointers).
    """
    rhs_key = _function_key(rhs)
    monitor_key = _function_key(monitor)
    template_key = _template_digest(template)
    if rhs_key is None or monitor_key is None or template_key is None:
        return None
    namespace = dict(template.__globals__, rhs=rhs, monitor=monitor, **constants)
    key = (rhs_key, monitor_key, template_key)
    if constants:
        # a jitted function among them (a model's output row) is keyed by its source
        keyed = {}
        for const, value in constants.items():
            if isinstance(value, numba.core.registry.CPUDispatcher):
                value = _function_key(value)
                if value is None:
                    return None
            keyed[const] = value
        key += (tuple(sorted(keyed.items())),)
    # A name of its own: Numba names a function's machine code and environment after its
    # qualified name and a counter of the compiling process, so two kernels compiled
    # first thing in two processes got the same symbols, and the second loaded beside
    # the first into one process ran with the first's environment (a crash).
    name = f"{template.__name__}_{hashlib.sha256(repr(key).encode()).hexdigest()[:16]}"
    py_func = pytypes.FunctionType(template.__code__, namespace, name)
    py_func.__qualname__ = name
    kernel = numba.njit(nogil=True)(py_func)
    kernel._cache = _SpecialisedCache(py_func, key)
    return kernel


def _template_digest(template):
    """Return the digest of a template's file and of the jitted functions it reaches."""
    own = _file_digest(inspect.getsourcefile(template))
    if own is None:
        return None
    parts = [own, _file_digest(__file__) or ""]
    seen = {inspect.getsourcefile(template)}
    for value in template.__globals__.values():
        if isinstance(value, numba.core.registry.CPUDispatcher):
            sub = _source_digest(value, seen)
            if sub is None:
                return None
            parts.append(sub)
    return hashlib.sha256("".join(parts).encode()).hexdigest()


#: The one signature :func:`integrate` calls a specialised kernel with (it converts its
#: arguments to these types), so that :func:`compile_kernel` can compile it ahead.
SPECIALISED_SIGNATURE = (
    types.float64, types.float64[::1], types.float64[::1], types.float64[::1],
    types.float64[:, ::1], types.float64, types.float64, types.float64, types.float64,
    types.int64,
)


def compile_kernel(rhs, monitor, *, n_states=None, specialise=True, wait=True):
    """Compile, or load from the disk cache, the kernel :func:`integrate` runs for a model.

    ``n_states`` is the size of the state vector :func:`integrate` will get (``y0.size``):
    the kernel is compiled for it (see :func:`_specialise`); None gives the kernel for
    any size, which :func:`integrate` does not use. Call it before timing a run, so that
    the time measured is the integration's only:
    the first call of a model on a machine compiles it (seconds), later processes load
    it (about 0.3 s), later calls in the same process return at once. With ``wait``, a
    child process compiling this kernel
    (:func:`tetherdeploy.compile_cache.compile_in_background`) is waited for first,
    and the kernel is then loaded from the cache. Returns the kernel (the shared one
    where :func:`integrate` would use it).
    """
    _check_jitted("rhs", rhs)
    _check_jitted("monitor", monitor)
    kernel = _specialise(rhs, monitor, n_states) if specialise else None
    if kernel is None:
        return _kernel()
    if not kernel.overloads:
        if wait:
            background.wait_for(rhs)
        kernel.compile(SPECIALISED_SIGNATURE)
    return kernel


def _check_jitted(name, function):
    """Raise TypeError unless ``function`` is a Numba CPU dispatcher."""
    if not isinstance(function, numba.core.registry.CPUDispatcher):
        raise TypeError(
            f"{name} must be a function compiled with @numba.njit(cache=True), "
            f"got {function!r}"
        )


def _as_vector(name, value, ndim):
    """Return ``value`` as a writeable C-contiguous float64 array of ``ndim`` dimensions."""
    array = np.require(np.asarray(value, dtype=np.float64), requirements=["C", "W"])
    if array.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {array.shape}")
    return array


def _as_float(name, value, *, allow_inf=False):
    """Return ``value`` as a float, rejecting NaN (and infinity unless allowed)."""
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return number


def integrate(
    rhs,
    monitor,
    t0,
    y0,
    t_eval,
    params,
    table,
    rtol,
    atol,
    max_step=np.inf,
    first_step=0.0,
    max_steps=10_000_000,
    *,
    specialise=True,
):
    """Integrate ``y' = rhs(t, y)`` with DOP853 and sample it at the times ``t_eval``.

    The same method, error norm, step-size control and initial step as
    ``scipy.integrate.solve_ivp(method="DOP853")``, in one compiled loop; the result
    at each ``t_eval`` comes from the 7th-order dense output of the step that contains
    it (or is the step end itself). Failures are returned as a status code, never
    raised, so that batches keep going.

    Parameters
    ----------
    rhs : numba dispatcher
        ``rhs(t, y, params, table, dydt) -> None``, compiled with
        ``@numba.njit(cache=True)``, writing the derivative of ``y`` into ``dydt``.
    monitor : numba dispatcher
        ``monitor(t, y, params, table) -> float``; a change from > 0 at one accepted
        step to <= 0 at the next counts as one event. :func:`no_monitor` counts none.
    t0 : float
        Initial time, s.
    y0 : array_like, shape (n,)
        Initial state (SI units of the model).
    t_eval : array_like, shape (m,)
        Output times, s, sorted, ``t_eval[0] >= t0``; the last one is the end time.
    params : array_like, shape (p,)
        Model parameters, passed through to ``rhs`` and ``monitor``.
    table : array_like, shape (r, c)
        Tabulated inputs (such as the reel program), passed through.
    rtol, atol : float
        Relative and absolute tolerance of the local error, as in scipy; ``rtol``
        below ``100 eps`` is raised to it, as scipy does (without the warning).
    max_step : float, optional
        Largest step, s. Default no limit.
    first_step : float, optional
        First trial step, s; 0 (default) selects it as scipy does, at the cost of one
        evaluation of ``rhs``.
    max_steps : int, optional
        Number of accepted steps after which the run stops with status 1.
    specialise : bool, optional
        True (default): run a kernel compiled for this ``rhs`` and ``monitor``, with
        both inlined (about twice as fast on a light right-hand side; compiled once
        per model and machine, then loaded from the disk cache). False, or functions
        without a source file: the shared kernel :func:`dop853` calling them through
        function pointers (compiled once for all models).

    Returns
    -------
    Y : ndarray, shape (m, n)
        State at each ``t_eval``; rows after a failure are NaN.
    nsteps : int
        Accepted steps.
    nfev : int
        Evaluations of ``rhs`` (12 per trial step, 3 per step whose interpolant is
        used, 1 for the initial derivative, 1 for the initial step selection).
    status : int
        0 success, 1 max_steps reached, 2 step size underflow, 3 non-finite state;
        :data:`STATUS_MESSAGES` has a sentence for each.
    n_events : int
        Number of accepted steps across which ``monitor`` went from > 0 to <= 0.
        Two crossings inside one step cancel and are not seen.
    t_first_event : float
        Time of the first event, s, by bisection on the dense output to adjacent
        floats; NaN when there is none.

    Raises
    ------
    TypeError
        If ``rhs`` or ``monitor`` is not a Numba-compiled function.
    ValueError
        If an argument is out of its allowed range (the message says which).

    Examples
    --------
    >>> import numba
    >>> @numba.njit  # cache=True in a model file; a doctest has no file to cache by
    ... def decay(t, y, params, table, dydt):
    ...     dydt[0] = -params[0] * y[0]
    >>> Y, nsteps, nfev, status, n, t_ev = integrate(
    ...     decay, no_monitor, 0.0, [1.0], [0.0, 1.0], [2.0], np.zeros((1, 1)),
    ...     1e-10, 1e-10)
    >>> bool(abs(Y[-1, 0] - np.exp(-2.0)) < 1e-9), status
    (True, 0)
    """
    _check_jitted("rhs", rhs)
    _check_jitted("monitor", monitor)
    t0 = _as_float("t0", t0)
    y0 = _as_vector("y0", y0, 1)
    t_eval = _as_vector("t_eval", t_eval, 1)
    params = _as_vector("params", params, 1)
    table = _as_vector("table", table, 2)
    if t_eval.size == 0:
        raise ValueError("t_eval must hold at least one time (the end time), got none")
    if not np.all(np.isfinite(t_eval)):
        raise ValueError(f"t_eval must be finite, got {t_eval!r}")
    if np.any(np.diff(t_eval) < 0.0):
        raise ValueError("t_eval must be sorted in increasing order")
    if t_eval[0] < t0:
        raise ValueError(f"t_eval[0] must be >= t0 = {t0!r}, got {t_eval[0]!r}")
    rtol = _as_float("rtol", rtol)
    atol = _as_float("atol", atol)
    if rtol < 0.0 or atol < 0.0 or rtol == atol == 0.0:
        raise ValueError(
            f"rtol and atol must be >= 0 and not both 0, got rtol={rtol!r}, atol={atol!r}"
        )
    max_step = _as_float("max_step", max_step, allow_inf=True)
    if not max_step > 0.0:
        raise ValueError(f"max_step must be > 0 s, got {max_step!r}")
    first_step = _as_float("first_step", first_step)
    if first_step < 0.0 or first_step > t_eval[-1] - t0:
        raise ValueError(
            f"first_step must be 0 (automatic) or in (0, {t_eval[-1] - t0!r}] s, "
            f"got {first_step!r}"
        )
    if int(max_steps) != max_steps or max_steps < 0:
        raise ValueError(f"max_steps must be an integer >= 0, got {max_steps!r}")
    kernel = _specialise(rhs, monitor, y0.size) if specialise else None
    if kernel is not None:
        if not kernel.overloads:  # first call: maybe a child process is compiling it
            compile_kernel(rhs, monitor, n_states=y0.size)
        return kernel(
            t0, y0, t_eval, params, table, rtol, atol, max_step, first_step,
            int(max_steps),
        )
    return _kernel()(
        rhs, monitor, t0, y0, t_eval, params, table, rtol, atol, max_step, first_step,
        int(max_steps),
    )


def integrate_scipy(rhs_python, t0, y0, t_eval, rtol, atol, monitor_python=None):
    """Integrate with ``scipy.integrate.solve_ivp(method="DOP853")``: the reference route.

    A baseline for tests and benchmarks, not for production: the same tuple as
    :func:`integrate`, computed by scipy with a plain-Python right-hand side.

    Parameters
    ----------
    rhs_python : callable
        ``rhs_python(t, y) -> ndarray``, the derivative, as solve_ivp wants it.
    t0, y0, t_eval, rtol, atol
        As in :func:`integrate`.
    monitor_python : callable, optional
        ``monitor_python(t, y) -> float``; its downward zero crossings are counted with
        a solve_ivp event of direction -1 (which also counts a change from exactly 0 to
        below 0, unlike :func:`integrate`).

    Returns
    -------
    tuple
        ``(Y, nsteps, nfev, status, n_events, t_first_event)`` as :func:`integrate`;
        ``nsteps`` is counted by an event function that never triggers (solve_ivp calls
        every event once at the start and once per accepted step), ``nfev`` includes
        the evaluations spent locating events, and a solve_ivp failure maps to status
        2 (the only way scipy's DOP853 fails).
    """
    from scipy.integrate import solve_ivp

    t_eval = np.asarray(t_eval, dtype=np.float64)
    y0 = np.asarray(y0, dtype=np.float64)
    calls = [0]

    def step_counter(t, y):
        calls[0] += 1
        return 1.0

    events = [step_counter]
    if monitor_python is not None:

        def crossing(t, y):
            return monitor_python(t, y)

        crossing.direction = -1.0
        events.append(crossing)
    solution = solve_ivp(
        rhs_python,
        (float(t0), float(t_eval[-1])),
        y0,
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        events=events,
    )
    Y = np.full((t_eval.size, y0.size), np.nan)
    Y[: solution.t.size] = solution.y.T
    status = STATUS_SUCCESS if solution.status == 0 else STATUS_STEP_UNDERFLOW
    n_events = 0
    t_first_event = np.nan
    if monitor_python is not None and solution.t_events[1].size:
        n_events = int(solution.t_events[1].size)
        t_first_event = float(solution.t_events[1][0])
    return Y, calls[0] - 1, int(solution.nfev), status, n_events, t_first_event
