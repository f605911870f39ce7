"""DOP853 for many independent lanes at once: the tableau, one stage combination, the error norm,
the 7th-order dense output and a vectorised root finder (numerics only; no physics here).

The coefficients are the published ones of Hairer's ``dop853.f`` (Hairer, Norsett & Wanner,
"Solving Ordinary Differential Equations I", 2nd ed., sec. II.5 and II.10), the same decimal
literals as scipy.integrate's DOP853 and as the C integrator (fmu_src/c/tmp_ode.c). Arrays hold
one column per lane: a state is (4, n), the stages (16, 4, n). Every operation is element-wise
(no BLAS reductions), so a lane's numbers do not depend on the other lanes of its batch.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Row = tuple[tuple[int, float], ...]

N_STAGES = 12
"""Stages of one step; stage 12 is f(t + h, x_new) (first same as last), 13-15 the dense output's."""
N_STAGES_EXTENDED = 16
ERROR_EXPONENT = -1.0 / 8.0  # the error estimator is of order 7
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0

NODES = (
    0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510, 0.281649658092772603273242802490, 0.333333333333333333333333333333,
    0.25, 0.307692307692307692307692307692, 0.651282051282051282051282051282,
    0.6, 0.857142857142857142857142857142, 1.0,
    1.0, 0.1, 0.2,
    0.777777777777777777777777777778,
)
COUPLINGS: tuple[tuple[tuple[int, float], ...], ...] = (
    (),
    ((0, 5.26001519587677318785587544488e-2),),
    ((0, 1.97250569845378994544595329183e-2), (1, 5.91751709536136983633785987549e-2)),
    ((0, 2.95875854768068491816892993775e-2), (2, 8.87627564304205475450678981324e-2)),
    ((0, 2.41365134159266685502369798665e-1), (2, -8.84549479328286085344864962717e-1),
     (3, 9.24834003261792003115737966543e-1)),
    ((0, 3.7037037037037037037037037037e-2), (3, 1.70828608729473871279604482173e-1),
     (4, 1.25467687566822425016691814123e-1)),
    ((0, 3.7109375e-2), (3, 1.70252211019544039314978060272e-1), (4, 6.02165389804559606850219397283e-2),
     (5, -1.7578125e-2)),
    ((0, 3.70920001185047927108779319836e-2), (3, 1.70383925712239993810214054705e-1),
     (4, 1.07262030446373284651809199168e-1), (5, -1.53194377486244017527936158236e-2),
     (6, 8.27378916381402288758473766002e-3)),
    ((0, 6.24110958716075717114429577812e-1), (3, -3.36089262944694129406857109825),
     (4, -8.68219346841726006818189891453e-1), (5, 2.75920996994467083049415600797e1),
     (6, 2.01540675504778934086186788979e1), (7, -4.34898841810699588477366255144e1)),
    ((0, 4.77662536438264365890433908527e-1), (3, -2.48811461997166764192642586468),
     (4, -5.90290826836842996371446475743e-1), (5, 2.12300514481811942347288949897e1),
     (6, 1.52792336328824235832596922938e1), (7, -3.32882109689848629194453265587e1),
     (8, -2.03312017085086261358222928593e-2)),
    ((0, -9.3714243008598732571704021658e-1), (3, 5.18637242884406370830023853209),
     (4, 1.09143734899672957818500254654), (5, -8.14978701074692612513997267357),
     (6, -1.85200656599969598641566180701e1), (7, 2.27394870993505042818970056734e1),
     (8, 2.49360555267965238987089396762), (9, -3.0467644718982195003823669022)),
    ((0, 2.27331014751653820792359768449), (3, -1.05344954667372501984066689879e1),
     (4, -2.00087205822486249909675718444), (5, -1.79589318631187989172765950534e1),
     (6, 2.79488845294199600508499808837e1), (7, -2.85899827713502369474065508674),
     (8, -8.87285693353062954433549289258), (9, 1.23605671757943030647266201528e1),
     (10, 6.43392746015763530355970484046e-1)),
    ((0, 5.42937341165687622380535766363e-2), (5, 4.45031289275240888144113950566),
     (6, 1.89151789931450038304281599044), (7, -5.8012039600105847814672114227),
     (8, 3.1116436695781989440891606237e-1), (9, -1.52160949662516078556178806805e-1),
     (10, 2.01365400804030348374776537501e-1), (11, 4.47106157277725905176885569043e-2)),
    ((0, 5.61675022830479523392909219681e-2), (6, 2.53500210216624811088794765333e-1),
     (7, -2.46239037470802489917441475441e-1), (8, -1.24191423263816360469010140626e-1),
     (9, 1.5329179827876569731206322685e-1), (10, 8.20105229563468988491666602057e-3),
     (11, 7.56789766054569976138603589584e-3), (12, -8.298e-3)),
    ((0, 3.18346481635021405060768473261e-2), (5, 2.83009096723667755288322961402e-2),
     (6, 5.35419883074385676223797384372e-2), (7, -5.49237485713909884646569340306e-2),
     (10, -1.08347328697249322858509316994e-4), (11, 3.82571090835658412954920192323e-4),
     (12, -3.40465008687404560802977114492e-4), (13, 1.41312443674632500278074618366e-1)),
    ((0, -4.28896301583791923408573538692e-1), (5, -4.69762141536116384314449447206),
     (6, 7.68342119606259904184240953878), (7, 4.06898981839711007970213554331),
     (8, 3.56727187455281109270669543021e-1), (12, -1.39902416515901462129418009734e-3),
     (13, 2.9475147891527723389556272149), (14, -9.15095847217987001081870187138)),
)
ERROR_5 = ((0, 0.1312004499419488073250102996e-1), (5, -0.1225156446376204440720569753e+1), (6, -0.4957589496572501915214079952), (7, 0.1664377182454986536961530415e+1), (8, -0.3503288487499736816886487290), (9, 0.3341791187130174790297318841), (10, 0.8192320648511571246570742613e-1), (11, -0.2235530786388629525884427845e-1))
ERROR_3_SUBTRACTED = ((0, 0.244094488188976377952755905512), (8, 0.733846688281611857341361741547), (11, 0.220588235294117647058823529412e-1))
DENSE: tuple[tuple[tuple[int, float], ...], ...] = (
    ((0, -0.84289382761090128651353491142e+1), (5, 0.56671495351937776962531783590),
     (6, -0.30689499459498916912797304727e+1), (7, 0.23846676565120698287728149680e+1),
     (8, 0.21170345824450282767155149946e+1), (9, -0.87139158377797299206789907490),
     (10, 0.22404374302607882758541771650e+1), (11, 0.63157877876946881815570249290),
     (12, -0.88990336451333310820698117400e-1), (13, 0.18148505520854727256656404962e+2),
     (14, -0.91946323924783554000451984436e+1), (15, -0.44360363875948939664310572000e+1)),
    ((0, 0.10427508642579134603413151009e+2), (5, 0.24228349177525818288430175319e+3),
     (6, 0.16520045171727028198505394887e+3), (7, -0.37454675472269020279518312152e+3),
     (8, -0.22113666853125306036270938578e+2), (9, 0.77334326684722638389603898808e+1),
     (10, -0.30674084731089398182061213626e+2), (11, -0.93321305264302278729567221706e+1),
     (12, 0.15697238121770843886131091075e+2), (13, -0.31139403219565177677282850411e+2),
     (14, -0.93529243588444783865713862664e+1), (15, 0.35816841486394083752465898540e+2)),
    ((0, 0.19985053242002433820987653617e+2), (5, -0.38703730874935176555105901742e+3),
     (6, -0.18917813819516756882830838328e+3), (7, 0.52780815920542364900561016686e+3),
     (8, -0.11573902539959630126141871134e+2), (9, 0.68812326946963000169666922661e+1),
     (10, -0.10006050966910838403183860980e+1), (11, 0.77771377980534432092869265740),
     (12, -0.27782057523535084065932004339e+1), (13, -0.60196695231264120758267380846e+2),
     (14, 0.84320405506677161018159903784e+2), (15, 0.11992291136182789328035130030e+2)),
    ((0, -0.25693933462703749003312586129e+2), (5, -0.15418974869023643374053993627e+3),
     (6, -0.23152937917604549567536039109e+3), (7, 0.35763911791061412378285349910e+3),
     (8, 0.93405324183624310003907691704e+2), (9, -0.37458323136451633156875139351e+2),
     (10, 0.10409964950896230045147246184e+3), (11, 0.29840293426660503123344363579e+2),
     (12, -0.43533456590011143754432175058e+2), (13, 0.96324553959188282948394950600e+2),
     (14, -0.39177261675615439165231486172e+2), (15, -0.14972683625798562581422125276e+3)),
)
"""Nodes c_s, the nonzero couplings a_sj of each stage s (row 12: the 8th-order weights b_j),
the 5th-order error weights, the entries of b that the 3rd-order estimate changes, and the four
highest coefficients of the dense output over the 16 stages."""

B_ROW: Row = COUPLINGS[N_STAGES]
ERROR_5_ROW: Row = ERROR_5
ERROR_3_ROW: Row = tuple((j, b - dict(ERROR_3_SUBTRACTED).get(j, 0.0)) for j, b in B_ROW)


def weights(row: Row) -> FloatArray:
    """A row's coefficients as one dense vector over the stages 0 .. m-1 (zeros between), for :func:`combine`."""
    w = np.zeros(max(j for j, _ in row) + 1)
    for j, a in row:
        w[j] = a
    return w


STAGE_WEIGHTS: tuple[FloatArray | None, ...] = tuple(weights(r) if r else None for r in COUPLINGS)
B_WEIGHTS, ERROR_5_WEIGHTS, ERROR_3_WEIGHTS = weights(B_ROW), weights(ERROR_5_ROW), weights(ERROR_3_ROW)
DENSE_WEIGHTS: tuple[FloatArray, ...] = tuple(weights(r) for r in DENSE)
"""The rows above as dense vectors, built once."""


def combine(K: np.ndarray, row: Row | FloatArray) -> FloatArray:
    """sum_j a_j K[j], element-wise, the terms added in the order j = 0, 1, ... (no BLAS: bit-reproducible).

    ``row`` is a :data:`Row` or its :func:`weights`. One ``np.einsum`` call (no BLAS, no
    reordering of the sum for one output element) instead of two NumPy calls per term: in a batch
    of a few hundred lanes the calls, not the arithmetic, cost the time. It equals the term-by-term
    sum a_0 K[0] + a_1 K[1] + ... bit for bit for any number of lanes (the zero coefficients add
    exact zeros), so a lane's numbers do not depend on its batch (tests/test_batch_accuracy.py
    checks both on the installed NumPy).
    """
    w = row if isinstance(row, np.ndarray) else weights(row)
    return np.einsum("s,s...->...", w, K[: w.shape[0]])


def combine_terms(K: np.ndarray, row: Row) -> FloatArray:
    """:func:`combine` term by term, a_0 K[0] + a_1 K[1] + ... over the nonzero coefficients (its check)."""
    (j0, a0), *rest = row
    out = a0 * K[j0]
    for j, a in rest:
        out = out + a * K[j]
    return out


def rms(v: FloatArray) -> FloatArray:
    """Root mean square over the state components (axis 0), per lane."""
    return np.sqrt(np.sum(v * v, axis=0) / v.shape[0])


def error_norm(K: np.ndarray, h: FloatArray, scale: FloatArray) -> FloatArray:
    """Hairer's error norm of each lane's step (the 5th-order estimate corrected by the 3rd-order one)."""
    e5 = np.sum((combine(K, ERROR_5_WEIGHTS) / scale) ** 2, axis=0)
    e3 = np.sum((combine(K, ERROR_3_WEIGHTS) / scale) ** 2, axis=0)
    denom = e5 + 0.01 * e3
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denom > 0, h * e5 / np.sqrt(denom * scale.shape[0]), 0.0)


def step_factor(err: FloatArray) -> FloatArray:
    """0.9 err^(-1/8), as three square roots (no pow; inf where err = 0)."""
    with np.errstate(divide="ignore"):
        return SAFETY / np.sqrt(np.sqrt(np.sqrt(err)))


def stage_states(f: Callable[[FloatArray], FloatArray], K: np.ndarray, x: FloatArray, h: FloatArray,
                 stages: range) -> None:
    """Fill K[s] = f(x + h sum_j a_sj K[j]) for the stages ``stages``, in order."""
    for s in stages:
        w = STAGE_WEIGHTS[s]
        if w is None:  # stage 0 is f(x) itself
            raise ValueError("stage 0 is not a combination of the others")
        K[s] = f(x + h * combine(K, w))


def dense_coefficients(K: np.ndarray, x_old: FloatArray, x_new: FloatArray, h: FloatArray) -> FloatArray:
    """The 7 coefficient rows (7, 4, n) of the dense output from the 16 stages of each step."""
    f_old, f_new = K[0], K[N_STAGES]
    delta = x_new - x_old
    coeffs = [delta, h * f_old - delta, 2.0 * delta - h * (f_new + f_old)]
    coeffs += [h * combine(K, w) for w in DENSE_WEIGHTS]
    return np.array(coeffs)


def dense_value(F: FloatArray, x_old: FloatArray, theta: FloatArray) -> FloatArray:
    """The dense output at the step fractions ``theta`` (Hairer's nested form, highest term first)."""
    y = np.zeros_like(x_old)
    for i in range(F.shape[0] - 1, -1, -1):
        y = (y + F[i]) * (theta if i % 2 == 0 else 1.0 - theta)
    return y + x_old


def find_roots(g: Callable[[FloatArray, IntArray], FloatArray], g0: FloatArray, g1: FloatArray, *,
               tol: float = 1e-13, iterations: int = 80) -> FloatArray:
    """Step fractions theta in (0, 1] where each entry's ``g`` falls through zero (Illinois method).

    ``g(theta, which)`` evaluates the event function of the entries ``which`` at their step
    fractions ``theta``; ``g0 >= 0 >= g1`` are its values at the ends of the step. The result
    is the end of the final bracket on the side where g <= 0 (just after the crossing), so the
    state handed to the next mode is on the far side of the switching surface.
    """
    out = np.ones(g0.size)
    live = np.flatnonzero((g0 > 0.0) & (g1 < 0.0))
    a, b = np.zeros(live.size), np.ones(live.size)
    ga, gb = g0[live].astype(float), g1[live].astype(float)
    last = np.zeros(live.size, dtype=np.int8)  # which end was replaced last: +1 b, -1 a
    for _ in range(iterations):
        if live.size == 0:
            break
        theta = b - gb * (b - a) / (gb - ga)
        theta = np.where((theta > a) & (theta < b), theta, 0.5 * (a + b))
        gt = g(theta, live)
        below = gt <= 0.0
        replaced = np.where(below, 1, -1).astype(np.int8)
        twice = replaced == last
        a, ga = np.where(below, a, theta), np.where(below, np.where(twice, 0.5 * ga, ga), gt)
        b, gb = np.where(below, theta, b), np.where(below, gt, np.where(twice, 0.5 * gb, gb))
        last = replaced
        done = (b - a <= tol) | (gt == 0.0)
        out[live[done]] = b[done]
        keep = ~done
        live, a, b, ga, gb, last = live[keep], a[keep], b[keep], ga[keep], gb[keep], last[keep]
    out[live] = b
    return out
