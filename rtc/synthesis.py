r"""Linear servo synthesis: internal-model controllers, PID, discretisation.

Notation follows Güler & Özgüler, Sec. III-B, for one SISO channel:

* plant ``P = p/q`` (a continuous ``control.TransferFunction``; for the arm
  ``P = 1/(J s^2)`` with ``J`` [kg m^2], input torque [N m], output angle [rad]);
* error ``e = r - y``, controller ``u = C e`` with ``C = p_c / q_c``, plant
  ``y = P (u - d)`` (Eq. 3: the disturbance torque subtracts from the input);
* reference and disturbance generators ``r(s)``, ``d(s)``: ``R = 1/r``,
  ``D = 1/d`` (anti-Hurwitz: roots in the closed right half-plane);
* internal model ``l = LCM(d / GCD(d, p), r / GCD(r, q))`` (monic, Eq. 5), the
  controller ``C = p_c / (l qbar_c)``, and the characteristic polynomial
  ``Delta = p p_c + q l qbar_c``.

Polynomials are 1-D float arrays of coefficients, highest power first (as in
``numpy.polyval`` and python-control).

**Minimal degree.** With ``n = deg q + deg l``, the unique solution with
``deg p_c <= n - 1`` and ``deg qbar_c = deg q - 1`` exists iff ``(p, q l)`` is
coprime; it gives a proper controller of order ``deg l + deg q - 1`` and
``deg Delta = 2 deg q + deg l - 1`` closed-loop poles (7 for the paper's
``1/(J s^2)`` with ``d = s^2 (s^2 + w0^2)``).

**Leading coefficient.** A pole list sets ``Delta = lc(q) * prod(s - s_i)``,
where ``lc(q)`` is the leading coefficient of the plant denominator *as stored
in the transfer function*; for a strictly proper plant this makes ``qbar_c``
monic.  So ``tf([1], [J, 0, 0])`` with seven poles at -1 gives the paper's
``Delta = J (s + 1)^7`` and ``mu = 7``.

**Root tolerance.** Roots are compared with :data:`ROOT_TOL` relative to
``max(1, |root|)``: a plant zero or pole within that distance of a generator
root counts as equal to it.  Named generators (``"step"``, ``"ramp"``,
``"sine:w"``) have exact roots ``0`` and ``±jw``; generators given as
polynomials are factored with ``numpy.roots`` and clustered with
:data:`CLUSTER_TOL` (repeated roots come back perturbed by ``eps**(1/m)``).

**Discretisation.** Controllers are realised as a block-diagonal state space
whose internal-model blocks are structured (chains of integrators, rotation
blocks), so the discrete internal model is exact: ``z = 1`` with its
multiplicity and ``z = exp(±j w T)`` hold up to rounding of ``cos``/``sin``.
:func:`discretize` samples a continuous controller by zero-order hold (matrix
exponential, internal-model blocks in closed form);
:func:`discrete_internal_model_design` solves the Diophantine equation for the
ZOH-sampled plant directly, in the delta operator ``w = (z - 1)/T`` so the
problem stays as well conditioned as in continuous time.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from numbers import Real

import control
import numpy as np
import numpy.typing as npt
from scipy.linalg import expm
from scipy.optimize import linear_sum_assignment

from rtc.errors import SynthesisError
from rtc.validation import finite_float

__all__ = [
    "CLUSTER_TOL",
    "DEFAULT_POLE_RTOL",
    "ROOT_TOL",
    "SOLVE_RTOL",
    "Block",
    "DiscreteInternalModelDesign",
    "DiscretizationWarning",
    "InternalModelDesign",
    "Mode",
    "PidDesign",
    "SisoRealization",
    "discrete_internal_model_design",
    "discrete_loop_report",
    "discretize",
    "generator_modes",
    "internal_model",
    "internal_model_controller",
    "internal_model_design",
    "loop_report",
    "pid_controller",
    "realize",
    "required_pole_count",
    "signal_generator",
]

ROOT_TOL = 1e-6
"""Relative distance (to ``max(1, |root|)``) under which two roots are equal."""

CLUSTER_TOL = 1e-4
"""Relative radius for grouping the ``numpy.roots`` of a generator polynomial."""

SOLVE_RTOL = 1e-10
"""Largest accepted relative residual of a Sylvester / partial-fraction solve."""

_MAX_COND = 1e13
"""Largest accepted condition number of a (scaled) Sylvester matrix."""

DEFAULT_POLE_RTOL = 0.1
"""Default tolerance of :func:`discrete_loop_report`, see there."""


class DiscretizationWarning(UserWarning):
    """The sampled closed loop's poles stray from the design."""


# --------------------------------------------------------------------------- polynomials


def _trim(p: np.ndarray) -> np.ndarray:
    """Drop exact leading zeros (keep at least one coefficient)."""
    nz = np.flatnonzero(p)
    return p[nz[0]:] if nz.size else p[-1:]


def _mul(*polys: np.ndarray) -> np.ndarray:
    out = np.array([1.0])
    for p in polys:
        out = np.convolve(out, p)
    return out


def _add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(len(a), len(b))
    return np.pad(a, (n - len(a), 0)) + np.pad(b, (n - len(b), 0))


def _pow(p: np.ndarray, k: int) -> np.ndarray:
    return _mul(*([p] * k))


def _pad(p: np.ndarray, n: int) -> np.ndarray:
    """``p`` left-padded with zeros to length ``n``; raises if it is longer."""
    p = _trim(p)
    if len(p) > n:
        raise SynthesisError(f"internal error: polynomial of degree {len(p) - 1} exceeds {n - 1}")
    return np.pad(p, (n - len(p), 0))


def _real_poly(roots: np.ndarray) -> np.ndarray:
    """Monic real polynomial with the given conjugate-closed roots, built from real factors."""
    out = np.array([1.0])
    for r in roots:
        if r.imag > 0:
            out = np.convolve(out, [1.0, -2.0 * r.real, r.real ** 2 + r.imag ** 2])
        elif r.imag == 0:
            out = np.convolve(out, [1.0, -r.real])
    return out


def _near(a: complex, b: complex) -> bool:
    return abs(a - b) <= ROOT_TOL * max(1.0, abs(a), abs(b))


def _count_near(root: complex, roots: np.ndarray) -> int:
    return int(sum(_near(root, r) for r in roots))


# --------------------------------------------------------------------------- modes


@dataclass(frozen=True)
class Mode:
    """A generator root (or conjugate pair) with multiplicity, in the s-plane.

    Attributes:
        re: real part [1/s].
        im: imaginary part [rad/s], ``>= 0``; ``> 0`` stands for the pair ``re ± j im``.
        mult: multiplicity (>= 1).
    """

    re: float
    im: float
    mult: int

    @property
    def root(self) -> complex:
        return complex(self.re, self.im)

    @property
    def degree(self) -> int:
        """Degree of the factor ``f(s)**mult``."""
        return self.mult * (2 if self.im > 0 else 1)

    def label(self, var: str = "s") -> str:
        """The root as text, e.g. ``"s = 0"`` or ``"s = ±0.5j"``."""
        if self.im == 0:
            return f"{var} = {self.re:g}"
        re = "" if self.re == 0 else f"{self.re:g}"
        return f"{var} = {re}±{self.im:g}j"

    def poly(self) -> np.ndarray:
        """``f(s)**mult`` with ``f = s - re`` or ``s^2 - 2 re s + re^2 + im^2``."""
        return _pow(_factor_poly(self.re, self.im), self.mult)

    def with_mult(self, mult: int) -> Mode:
        return Mode(self.re, self.im, mult)


def _factor_poly(re: float, im: float, mag2: float | None = None) -> np.ndarray:
    if im == 0:
        return np.array([1.0, -re])
    return np.array([1.0, -2.0 * re, re * re + im * im if mag2 is None else mag2])


def _lcm(*groups: tuple[Mode, ...] | list[Mode]) -> tuple[Mode, ...]:
    """Modes of the monic LCM: every root with its largest multiplicity."""
    out: list[Mode] = []
    for mode in (m for g in groups for m in g):
        for i, have in enumerate(out):
            if _near(have.root, mode.root):
                out[i] = have.with_mult(max(have.mult, mode.mult))
                break
        else:
            out.append(mode)
    return tuple(out)


def _modes_poly(modes: tuple[Mode, ...]) -> np.ndarray:
    return _mul(*(m.poly() for m in modes))


# --------------------------------------------------------------------------- generators

_NAMED = {"step": 1, "ramp": 2, "parabola": 3}


def _sine_mode(w: object, name: str) -> Mode:
    w = finite_float(f"{name} sine frequency", w, error=SynthesisError)
    if not w > 0:
        raise SynthesisError(
            f"{name} sine frequency must be > 0 [rad/s], got {w!r} (use 'step' for a constant)")
    return Mode(0.0, w, 1)


def _is_number(x: object) -> bool:
    return isinstance(x, (Real, np.number)) and not isinstance(x, bool)


def _atom_modes(spec: object, name: str) -> tuple[Mode, ...] | None:
    """Modes of a single named signal, or ``None`` if ``spec`` is not one."""
    if isinstance(spec, str):
        key, _, arg = spec.strip().lower().partition(":")
        key = key.strip()
        if key in _NAMED and not arg:
            return (Mode(0.0, 0.0, _NAMED[key]),)
        if key == "sine":
            if not arg.strip():
                raise SynthesisError(f"{name} 'sine' needs a frequency: 'sine:W' or ('sine', W), W > 0 [rad/s]")
            try:
                w = float(arg)
            except ValueError:
                raise SynthesisError(f"{name} sine frequency must be a number, got {arg.strip()!r}") from None
            return (_sine_mode(w, name),)
        raise SynthesisError(
            f"{name} signal {spec!r} is unknown; use 'step', 'ramp', 'parabola', 'sine:W', "
            "('sine', W), a list of these, or polynomial coefficients")
    if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[0], str) and _is_number(spec[1]):
        if spec[0].strip().lower() != "sine":
            raise SynthesisError(f"{name} signal {spec!r} is unknown; only ('sine', W) takes a parameter")
        return (_sine_mode(spec[1], name),)
    return None


def _poly_modes(coeffs: np.ndarray, name: str) -> tuple[Mode, ...]:
    """Factor a generator polynomial into modes; its roots must lie in Re >= 0."""
    if coeffs.ndim != 1 or coeffs.size == 0 or not np.all(np.isfinite(coeffs)):
        raise SynthesisError(f"{name} polynomial must be a 1-D array of finite numbers, got {coeffs!r}")
    c = _trim(coeffs)
    if c[0] == 0:
        raise SynthesisError(f"{name} polynomial must not be zero")
    roots = np.roots(c)
    modes: list[Mode] = []
    used = np.zeros(len(roots), bool)
    for i, r in enumerate(roots):
        if used[i]:
            continue
        tol = CLUSTER_TOL * max(1.0, abs(r))
        group = [j for j in range(len(roots)) if not used[j] and abs(roots[j] - r) <= tol]
        used[group] = True
        centre = roots[group].mean()
        re = 0.0 if abs(centre.real) <= tol else float(centre.real)
        im = 0.0 if abs(centre.imag) <= tol else float(centre.imag)
        if re < 0:
            raise SynthesisError(
                f"{name} generator root s = {complex(re, im):g} is in the open left half-plane; "
                "generators must be anti-Hurwitz (a decaying signal needs no internal model)")
        if im >= 0:
            modes.append(Mode(re, im, len(group)))
    modes_t = tuple(modes)
    rebuilt = c[0] * _modes_poly(modes_t)
    if len(rebuilt) != len(c) or np.max(np.abs(rebuilt - c)) > 1e-8 * np.max(np.abs(c)):
        raise SynthesisError(f"{name} polynomial {c!r} could not be factored reliably into generator roots")
    return modes_t


def generator_modes(spec: object, *, name: str = "signal") -> tuple[Mode, ...]:
    """Roots (with multiplicities) of a reference or disturbance generator.

    Args:
        spec: ``None`` (no signal: generator 1); a name ``"step"`` (s),
            ``"ramp"`` (s^2), ``"parabola"`` (s^3), ``"sine:W"`` or
            ``("sine", W)`` (s^2 + W^2, W > 0 [rad/s]); a list/tuple of these,
            meaning any *sum* of the listed signals (generator: their LCM, so
            ``["step", "ramp"]`` gives s^2); or polynomial coefficients
            (highest power first, a numpy array or a sequence of numbers)
            whose roots lie in the closed right half-plane.
        name: how to call the signal in error messages.

    Returns:
        The distinct roots as :class:`Mode` objects (pairs listed once).
    """
    if spec is None:
        return ()
    atom = _atom_modes(spec, name)
    if atom is not None:
        return atom
    if isinstance(spec, np.ndarray):
        return _poly_modes(np.asarray(spec, dtype=float), name)
    if isinstance(spec, (list, tuple)):
        if spec and all(_is_number(x) for x in spec):
            return _poly_modes(np.asarray(spec, dtype=float), name)
        return _lcm(*(generator_modes(s, name=name) for s in spec))
    raise SynthesisError(f"{name} must be a signal name, a list of names or polynomial coefficients, got {spec!r}")


def signal_generator(spec: object) -> np.ndarray:
    """The monic generator polynomial of ``spec`` (see :func:`generator_modes`).

    Example: ``signal_generator(["ramp", ("sine", 0.5)])`` -> ``s^2 (s^2 + 0.25)``.
    """
    return _modes_poly(generator_modes(spec))


# --------------------------------------------------------------------------- plant


def _plant_polys(plant: object, *, check_coprime: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``(p, q)`` of a continuous, proper SISO transfer function, validated."""
    if not isinstance(plant, control.TransferFunction):
        raise SynthesisError(f"plant must be a control.TransferFunction, got {type(plant).__name__}")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise SynthesisError(f"plant must be SISO, got {plant.noutputs}x{plant.ninputs}")
    if plant.dt not in (0, None):
        raise SynthesisError(f"plant must be continuous-time (dt=0), got dt={plant.dt!r}")
    num, den = control.tfdata(plant)
    p, q = (_trim(np.asarray(x[0][0], dtype=float)) for x in (num, den))
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        raise SynthesisError(f"plant coefficients must be finite, got num={p!r}, den={q!r}")
    if q[0] == 0 or p[0] == 0:
        raise SynthesisError("plant numerator and denominator must be nonzero")
    if len(p) > len(q):
        raise SynthesisError(f"plant must be proper: deg p = {len(p) - 1} > deg q = {len(q) - 1}")
    if check_coprime:
        zq = np.roots(q)
        for z in np.roots(p):
            if _count_near(z, zq):
                raise SynthesisError(
                    f"plant numerator and denominator share the root s = {_fmt(z)}; cancel it first "
                    "(control.minreal): feedback cannot move a hidden mode")
    return p, q


# --------------------------------------------------------------------------- internal model


def _internal_model_modes(p_roots: np.ndarray, q_roots: np.ndarray, reference: object,
                          disturbance: object, root_of=None, where: str = "") -> tuple[Mode, ...]:
    """s-plane modes of l (Eq. 5), checking that (l, p) is coprime.

    ``root_of(mode)`` gives a mode's root in the variable of ``p_roots`` and
    ``q_roots`` (default: the s-plane root); ``where`` qualifies messages.
    """
    root_of = root_of or (lambda m: m.root)
    r_modes = generator_modes(reference, name="reference")
    d_modes = generator_modes(disturbance, name="disturbance")

    def reduced(modes: tuple[Mode, ...], roots: np.ndarray) -> list[Mode]:
        """Modes of g / GCD(g, h) for a generator g and the roots of h."""
        out = []
        for m in modes:
            k = m.mult - min(m.mult, _count_near(root_of(m), roots))
            if k > 0:
                out.append(m.with_mult(k))
        return out

    l_modes = _lcm(reduced(d_modes, p_roots), reduced(r_modes, q_roots))
    for m in l_modes:
        if _count_near(root_of(m), p_roots):
            src = [n for n, g in (("reference", r_modes), ("disturbance", d_modes))
                   if any(_near(m.root, x.root) for x in g)]
            raise SynthesisError(
                f"no controller exists: the internal model l needs the pole {m.label()}{where} "
                f"(from the {' and '.join(src)} generator), but the plant has a zero there, so "
                "(l, p) is not coprime; that mode would be a fixed closed-loop pole on the "
                "stability boundary, so tracking/regulation and internal stability cannot both hold")
    return l_modes


def internal_model(plant: control.TransferFunction, *, reference: object = None,
                   disturbance: object = None) -> np.ndarray:
    """The monic internal model ``l = LCM(d/GCD(d,p), r/GCD(r,q))`` of Eq. 5.

    Raises:
        SynthesisError: ``(l, p)`` is not coprime (no controller exists); the
            message names the offending root.
    """
    p, q = _plant_polys(plant)
    return _modes_poly(_internal_model_modes(np.roots(p), np.roots(q), reference, disturbance))


def required_pole_count(plant: control.TransferFunction, *, reference: object = None,
                        disturbance: object = None) -> int:
    """Number of closed-loop poles of the minimal proper design: ``2 deg q + deg l - 1``."""
    p, q = _plant_polys(plant)
    l_modes = _internal_model_modes(np.roots(p), np.roots(q), reference, disturbance)
    return 2 * (len(q) - 1) + sum(m.degree for m in l_modes) - 1


# --------------------------------------------------------------------------- poles, solves


def _fmt(x: complex) -> str:
    """A pole as text: real ones without the ``+0j``."""
    x = complex(x)
    return f"{x.real:g}" if x.imag == 0 else f"{x:g}"


def _pole_array(poles: object, count: int, *, name: str, discrete: bool) -> np.ndarray:
    """Validated closed-loop poles: ``count`` of them, stable, conjugate-closed."""
    region = "inside the unit circle (|z| < 1)" if discrete else "in the open left half-plane (Re < 0)"
    if _is_number(poles) or isinstance(poles, complex):
        x = complex(poles)
        if x.imag != 0:
            raise SynthesisError(f"{name}: a single pole is repeated {count} times and must be real, got {x!r}")
        arr = np.full(count, x)
    else:
        try:
            arr = np.asarray(poles, dtype=complex).ravel()
        except (TypeError, ValueError):
            raise SynthesisError(f"{name} must be a number or a sequence of numbers, got {poles!r}") from None
        if arr.size != count:
            raise SynthesisError(
                f"{name}: this design places exactly {count} closed-loop poles "
                f"(the minimal proper controller), got {arr.size}")
    arr = np.where(np.abs(arr.imag) <= 1e-12 * np.maximum(1.0, np.abs(arr)), arr.real + 0j, arr)
    for i, x in enumerate(arr):
        if not np.isfinite(x):
            raise SynthesisError(f"{name}[{i}] must be finite, got {x!r}")
        if (abs(x) >= 1) if discrete else (x.real >= 0):
            raise SynthesisError(f"{name} must lie {region}; {name}[{i}] = {_fmt(x)} does not")
    tol = 1e-9 * np.maximum(1.0, np.abs(arr))
    for i, x in enumerate(arr):
        if x.imag != 0 and np.sum(np.abs(arr - x) <= tol) != np.sum(np.abs(arr - x.conjugate()) <= tol):
            raise SynthesisError(f"{name} must be closed under conjugation: {name}[{i}] = {_fmt(x)} "
                                 "has no partner of the same multiplicity")
    # Snap conjugate partners so the polynomial is exactly real.
    out = arr.copy()
    for i, x in enumerate(arr):
        if x.imag < 0:
            j = int(np.argmin(np.abs(arr - x.conjugate())))
            out[i] = arr[j].conjugate()
    return out


def _char_poly(char_poly: object, count: int) -> np.ndarray:
    """Validated user-given Delta: degree ``count``, finite, Hurwitz."""
    try:
        c = np.asarray(char_poly, dtype=float)
    except (TypeError, ValueError):
        raise SynthesisError(f"char_poly must be a 1-D array of finite numbers, got {char_poly!r}") from None
    if c.ndim != 1 or c.size == 0 or not np.all(np.isfinite(c)):
        raise SynthesisError(f"char_poly must be a 1-D array of finite numbers, got {char_poly!r}")
    c = _trim(c)
    if len(c) - 1 != count:
        raise SynthesisError(
            f"char_poly: this design needs a characteristic polynomial of degree {count} "
            f"({count} closed-loop poles), got degree {len(c) - 1}")
    roots = np.roots(c)
    bad = roots.real >= 0
    if np.any(bad):
        raise SynthesisError(f"char_poly is not Hurwitz: it has the root {_fmt(roots[bad][0])}")
    return c


def _solve(M: np.ndarray, b: np.ndarray, what: str) -> tuple[np.ndarray, float]:
    """Solve the square system ``M x = b`` with row/column scaling and a residual check.

    Returns:
        ``x`` and the condition number of the scaled matrix.
    """
    if M.size == 0:
        return np.zeros(0), 1.0
    col = np.linalg.norm(M, axis=0)
    col[col == 0] = 1.0
    Ms = M / col
    row = np.max(np.abs(Ms), axis=1)
    row[row == 0] = 1.0
    Ms /= row[:, None]
    cond = float(np.linalg.cond(Ms))
    if not cond < _MAX_COND:
        raise SynthesisError(f"{what}: the linear system is singular or too ill-conditioned (cond {cond:.1e})")
    x = np.linalg.solve(Ms, b / row) / col
    scale = np.linalg.norm(M, np.inf) * np.linalg.norm(x, np.inf) + np.linalg.norm(b, np.inf)
    res = np.linalg.norm(M @ x - b, np.inf) / scale if scale > 0 else 0.0
    if not (np.all(np.isfinite(x)) and res <= SOLVE_RTOL):
        raise SynthesisError(f"{what}: solve inaccurate (relative residual {res:.1e} > {SOLVE_RTOL:.0e}, cond {cond:.1e})")
    return x, cond


def _solve_combination(bases: list[np.ndarray], degrees: list[int], rhs: np.ndarray,
                       what: str) -> tuple[list[np.ndarray], float]:
    """Find polynomials ``x_i`` (``deg x_i <= degrees[i]``) with ``sum x_i bases_i = rhs``.

    The system must be square: ``len(rhs) == sum(degrees) + len(degrees)``
    (the generalised Sylvester matrix).
    """
    n = len(rhs)
    cols = []
    for base, d in zip(bases, degrees):
        for j in range(d, -1, -1):  # base * x^j
            cols.append(_pad(np.pad(base, (0, j)), n))
    M = np.column_stack(cols) if cols else np.zeros((n, 0))
    if M.shape[0] != M.shape[1]:
        raise SynthesisError(f"internal error: {what} system is {M.shape[0]}x{M.shape[1]}")
    x, cond = _solve(M, rhs, what)
    out, k = [], 0
    for d in degrees:
        out.append(x[k:k + d + 1])
        k += d + 1
    return out, cond


def _diophantine(p: np.ndarray, ql: np.ndarray, deg_qbar: int, delta: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Solve ``p p_c + (q l) qbar = delta`` with ``deg p_c <= deg(q l) - 1``.

    Raises if ``qbar``'s leading coefficient vanishes (possible only for a
    biproper plant): the controller would be improper.
    """
    n = len(ql) - 1
    (pc, qbar), cond = _solve_combination([p, ql], [n - 1, deg_qbar], _pad(delta, n + deg_qbar + 1),
                                          "Diophantine equation p*p_c + q*l*qbar_c = Delta")
    if not abs(qbar[0] * ql[0]) > 1e-9 * abs(delta[0]):
        raise SynthesisError(
            "no proper controller of minimal degree for this Delta: the leading coefficient of qbar_c "
            "vanishes (biproper plant with lc(Delta) = lc(p) lc(p_c)); give char_poly= with another "
            "leading coefficient")
    return pc, qbar, cond


# --------------------------------------------------------------------------- continuous IMP design


@dataclass(frozen=True, eq=False)
class InternalModelDesign:
    """Result of :func:`internal_model_design` (all polynomials in s).

    Attributes:
        plant: the plant ``P = p/q``.
        controller: ``C = p_c / (l qbar_c)``.
        p, q: plant numerator and denominator.
        l: monic internal model (Eq. 5).
        qbar: the free part of the controller denominator.
        pc: controller numerator.
        delta: closed-loop characteristic polynomial ``p p_c + q l qbar``.
        modes: roots of ``l`` with multiplicities.
        poles: design closed-loop poles (``None`` when ``char_poly`` was given).
        condition: condition number of the scaled Sylvester matrix.
    """

    plant: control.TransferFunction
    controller: control.TransferFunction
    p: np.ndarray
    q: np.ndarray
    l: np.ndarray
    qbar: np.ndarray
    pc: np.ndarray
    delta: np.ndarray
    modes: tuple[Mode, ...]
    poles: np.ndarray | None
    condition: float

    def report(self) -> dict:
        """:func:`loop_report` of this plant and controller."""
        return loop_report(self.plant, self.controller)


def internal_model_design(plant: control.TransferFunction, *, reference: object = None,
                          disturbance: object = None, poles: object = None,
                          char_poly: npt.ArrayLike | None = None) -> InternalModelDesign:
    """Minimal-degree proper internal-model controller for ``P = p/q`` (Sec. III-B/C).

    Args:
        plant: continuous SISO ``control.TransferFunction``, proper, ``p`` and
            ``q`` coprime.
        reference: reference generator spec (see :func:`generator_modes`).
        disturbance: input-disturbance generator spec.
        poles: the ``2 deg q + deg l - 1`` closed-loop poles [1/s] (Re < 0,
            conjugate-closed, repeats allowed), or one real number used for
            all of them.  ``Delta = lc(q) * prod(s - s_i)``.
        char_poly: alternatively ``Delta`` itself (Hurwitz, that degree).

    Raises:
        SynthesisError: no controller exists ((l, p) not coprime), invalid
            poles or generators, or an inaccurate solve.
    """
    p, q = _plant_polys(plant)
    if len(q) < 2:
        raise SynthesisError("plant must have at least one pole (deg q >= 1)")
    modes = _internal_model_modes(np.roots(p), np.roots(q), reference, disturbance)
    l = _modes_poly(modes)
    count = 2 * (len(q) - 1) + len(l) - 2
    if (poles is None) == (char_poly is None):
        raise SynthesisError(f"give exactly one of poles= (here {count} of them) or char_poly=")
    if poles is not None:
        pole_arr = _pole_array(poles, count, name="poles", discrete=False)
        delta = q[0] * _real_poly(pole_arr)
    else:
        pole_arr = None
        delta = _char_poly(char_poly, count)
    pc, qbar, cond = _diophantine(p, _mul(q, l), len(q) - 2, delta)
    controller = control.tf(_trim(pc), _mul(l, qbar))
    return InternalModelDesign(plant, controller, p, q, l, qbar, _trim(pc), delta, modes, pole_arr, cond)


def internal_model_controller(plant: control.TransferFunction, *, reference: object = None,
                              disturbance: object = None, poles: object = None,
                              char_poly: npt.ArrayLike | None = None) -> control.TransferFunction:
    """``C(s) = p_c / (l qbar_c)``; see :func:`internal_model_design` for the arguments.

    Example (the paper's controller, Sec. III-C)::

        C = internal_model_controller(control.tf([1], [J, 0, 0]),
                                      disturbance=["ramp", ("sine", w0)], poles=-1.0)
    """
    return internal_model_design(plant, reference=reference, disturbance=disturbance,
                                 poles=poles, char_poly=char_poly).controller


def loop_report(plant: control.TransferFunction, controller: control.TransferFunction) -> dict:
    """Closed-loop data of ``u = C e``, ``y = P (u - d)``.

    Returns:
        dict with ``char_poly`` (``p p_c + q q_c`` as stored in the TFs),
        ``closed_loop_poles`` (its roots), ``stable`` (bool), ``gain_margin``
        (ratio), ``phase_margin_deg``, ``stability_margin`` (min |1 + L|),
        ``phase_crossover`` and ``gain_crossover`` [rad/s]
        (``control.stability_margins`` of ``L = P C``).
    """
    p, q = _plant_polys(plant, check_coprime=False)
    num, den = control.tfdata(controller)
    pc, qc = (np.asarray(x[0][0], dtype=float) for x in (num, den))
    char = _trim(_add(_mul(p, pc), _mul(q, qc)))
    cl = np.roots(char)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # poles on the jw axis (the internal model) upset the grid
        gm, pm, sm, wpc, wgc, _ = control.stability_margins(plant * controller)
    return {"char_poly": char, "closed_loop_poles": cl, "stable": bool(np.all(cl.real < 0)),
            "gain_margin": float(gm), "phase_margin_deg": float(pm), "stability_margin": float(sm),
            "phase_crossover": float(wpc), "gain_crossover": float(wgc)}


# --------------------------------------------------------------------------- PID


@dataclass(frozen=True)
class PidDesign:
    """PID for ``P = 1/(J s^2)``: ``C = Kp + Ki/s + Kd s/(tf s + 1)`` (``tf = None``: ideal).

    Attributes:
        J: plant inertia [kg m^2].
        kp: proportional gain [N m/rad].
        ki: integral gain [N m/(rad s)].
        kd: derivative gain [N m s/rad].
        tf: derivative-filter time constant [s], or ``None`` for the ideal PID
            (implemented with velocity feedback, see :attr:`pi_controller`).
        char_poly: ``J s^3 + Kd s^2 + Kp s + Ki`` or, filtered,
            ``J tf s^4 + J s^3 + (Kp tf + Kd) s^2 + (Kp + Ki tf) s + Ki``.
        poles: the placed closed-loop poles [1/s], or ``None`` for given gains.
    """

    J: float
    kp: float
    ki: float
    kd: float
    tf: float | None
    char_poly: np.ndarray = field(repr=False)
    poles: np.ndarray | None = field(default=None, repr=False)

    def closed_loop_poles(self) -> np.ndarray:
        """The placed poles, or the roots of :attr:`char_poly` for given gains."""
        return self.poles if self.poles is not None else np.roots(self.char_poly)

    @property
    def controller(self) -> control.TransferFunction:
        """``C(s)``; improper ``(Kd s^2 + Kp s + Ki)/s`` when there is no filter."""
        if self.tf is None:
            return control.tf([self.kd, self.kp, self.ki], [1.0, 0.0])
        return control.tf([self.kp * self.tf + self.kd, self.kp + self.ki * self.tf, self.ki],
                          [self.tf, 1.0, 0.0])

    @property
    def pi_controller(self) -> control.TransferFunction:
        """``Kp + Ki/s``: the error part when D acts on the measured velocity."""
        return control.tf([self.kp, self.ki], [1.0, 0.0])

    @property
    def plant(self) -> control.TransferFunction:
        return control.tf([1.0], [self.J, 0.0, 0.0])


def _quartic_hurwitz_violation(a: np.ndarray) -> str | None:
    """First violated Routh–Hurwitz condition of ``a4 s^4 + ... + a0``, or ``None``."""
    if np.any(a <= 0):
        i = int(np.flatnonzero(a <= 0)[0])
        return f"all coefficients > 0 (coefficient of s^{len(a) - 1 - i} is {a[i]:g})"
    a4, a3, a2, a1, a0 = a
    b = a3 * a2 - a4 * a1
    if not b > 0:
        return f"a3*a2 > a4*a1 ({a3 * a2:g} <= {a4 * a1:g})"
    if not b * a1 > a3 * a3 * a0:
        return f"(a3*a2 - a4*a1)*a1 > a3^2*a0 ({b * a1:g} <= {a3 * a3 * a0:g})"
    return None


def pid_controller(J: float, *, poles: object = None, gains: tuple[float, float, float] | None = None,
                   filter_tc: float | None = None) -> PidDesign:
    """PID for ``1/(J s^2)`` by pole placement or from given gains.

    Args:
        J: inertia [kg m^2], > 0.
        poles: 3 closed-loop poles (ideal PID: ``Kd = J a2, Kp = J a1, Ki = J a0``
            for ``Delta = J (s^3 + a2 s^2 + a1 s + a0)``) or 4 (filtered PID; the
            filter time constant follows from the poles, ``tf = -1/sum(s_i)``).
            Re < 0, conjugate-closed, repeats allowed.
        gains: ``(Kp, Ki, Kd)`` instead of poles.
        filter_tc: derivative filter time constant ``tf`` [s] with ``gains``.

    Raises:
        SynthesisError: gains that cannot stabilise (names the Routh–Hurwitz
            condition: ``Ki > 0`` and ``J Ki < Kp Kd`` without filter), bad poles.
    """
    J = finite_float("J", J, error=SynthesisError, positive=True)
    if (poles is None) == (gains is None):
        raise SynthesisError("give exactly one of poles= (3, or 4 for a filtered D) or gains=(Kp, Ki, Kd)")
    if poles is not None:
        if filter_tc is not None:
            raise SynthesisError("filter_tc goes with gains=; with poles= give 4 poles for a filtered PID")
        return _pid_from_poles(J, poles)
    if len(gains) != 3:
        raise SynthesisError(f"gains must be (Kp, Ki, Kd), got {gains!r}")
    kp, ki, kd = (finite_float(n, g, error=SynthesisError) for n, g in zip(("Kp", "Ki", "Kd"), gains))
    if filter_tc is None:
        a = np.array([J, kd, kp, ki])
        why = "Ki > 0" if not ki > 0 else ("J*Ki < Kp*Kd" if not J * ki < kp * kd else None)
        if why is None and not (kp > 0 and kd > 0):
            why = "Kp > 0 and Kd > 0"
    else:
        tf = finite_float("filter_tc", filter_tc, error=SynthesisError, positive=True)
        a = np.array([J * tf, J, kp * tf + kd, kp + ki * tf, ki])
        why = _quartic_hurwitz_violation(a)
    if why is not None:
        raise SynthesisError(
            f"PID gains Kp={kp:g}, Ki={ki:g}, Kd={kd:g}" + ("" if filter_tc is None else f", tf={filter_tc:g}")
            + f" with J={J:g} cannot stabilise 1/(J s^2): Routh–Hurwitz condition {why} is violated")
    return PidDesign(J, kp, ki, kd, None if filter_tc is None else float(filter_tc), a)


def _pid_from_poles(J: float, poles: object) -> PidDesign:
    n = 1 if _is_number(poles) else len(np.atleast_1d(np.asarray(poles, dtype=complex)))
    if n not in (3, 4):
        raise SynthesisError(f"poles: a PID for 1/(J s^2) places 3 poles (ideal D) or 4 (filtered D), got {n}")
    arr = _pole_array(poles, n, name="poles", discrete=False)
    c = _real_poly(arr)
    if n == 3:
        return PidDesign(J, float(J * c[2]), float(J * c[3]), float(J * c[1]), None, J * c, arr)
    tf = 1.0 / c[1]
    ki = J * tf * c[4]
    kp = J * tf * c[3] - ki * tf
    kd = J * tf * c[2] - kp * tf
    return PidDesign(J, float(kp), float(ki), float(kd), float(tf), J * tf * c, arr)


# --------------------------------------------------------------------------- realisation


@dataclass(frozen=True)
class Block:
    """States ``start:stop`` of a :class:`SisoRealization` realise one factor.

    ``mode`` is the s-plane internal-model :class:`Mode`, or ``None`` for the
    remainder of the denominator (``qbar_c``).
    """

    start: int
    stop: int
    mode: Mode | None


@dataclass(frozen=True, eq=False)
class SisoRealization:
    """A SISO controller ``u = C x + D e`` in block-diagonal state space.

    Continuous (``dt == 0``): ``dx/dt = A x + B e``.  Discrete (``dt > 0``):
    ``u_k = C x_k + D e_k``, then ``x_{k+1} = A x_k + B e_k``.

    Attributes:
        A: (n, n).  B: (n,).  C: (n,).  D: scalar feed-through.
        dt: sample period [s], 0 for continuous.
        blocks: which states realise which denominator factor.
        design_poles: intended closed-loop poles (s-plane if continuous,
            z-plane if discrete), or ``None``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    dt: float
    blocks: tuple[Block, ...]
    design_poles: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return len(self.B)

    def internal_model_roots(self) -> np.ndarray:
        """Roots of the internal model with multiplicity, in s (continuous) or z (discrete)."""
        out = []
        for b in self.blocks:
            if b.mode is None:
                continue
            r = _mode_root(b.mode, "z" if self.dt else "s", self.dt)
            out += [r] * b.mode.mult + ([r.conjugate()] * b.mode.mult if b.mode.im > 0 else [])
        return np.array(out, dtype=complex)

    def internal_model_poly(self) -> np.ndarray:
        """The internal model polynomial in s or z, from the exact factors."""
        var = "z" if self.dt else "s"
        return _mul(*(_mode_factor(b.mode, var, self.dt) for b in self.blocks if b.mode is not None))

    def to_ss(self) -> control.StateSpace:
        return control.ss(self.A, self.B[:, None], self.C[None, :], [[self.D]], self.dt)

    def to_tf(self) -> control.TransferFunction:
        """Transfer function: exact factor denominators, numerator from Markov parameters.

        For display and interoperability: in coefficient form a discrete
        controller with poles near ``z = 1`` loses accuracy (relative errors
        ~1e-6 at 1 ms near the internal-model frequencies); simulate with
        :meth:`to_ss` or ``A, B, C, D``.
        """
        var = "z" if self.dt else "s"
        dens = []
        for b in self.blocks:
            if b.mode is not None:
                dens.append(_mode_factor(b.mode, var, self.dt))
            else:
                dens.append(np.real(np.poly(self.A[b.start:b.stop, b.start:b.stop])))
        den = _mul(*dens)
        num = _add(self.D * den, _markov_numerator(self.A, self.B, self.C, den))
        return control.tf(num, den, self.dt)


def _mode_root(mode: Mode, var: str, dt: float) -> complex:
    """The root of ``mode`` in s, z = e^{sT} or w = (z - 1)/T (upper member of a pair)."""
    if var == "s":
        return mode.root
    th = mode.im * dt
    if var == "z":
        rho = math.exp(mode.re * dt)
        return complex(rho * math.cos(th), rho * math.sin(th))
    em1 = math.expm1(mode.re * dt)
    re = (em1 * math.cos(th) - 2.0 * math.sin(0.5 * th) ** 2) / dt
    return complex(re, (1.0 + em1) * math.sin(th) / dt)


def _mode_factor(mode: Mode, var: str, dt: float) -> np.ndarray:
    """``f(var)**mult`` for ``mode``; the constant term is computed without cancellation."""
    r = _mode_root(mode, var, dt)
    if mode.im == 0:
        return _pow(np.array([1.0, -r.real]), mode.mult)
    if var == "s":
        mag2 = None
    elif var == "z":
        mag2 = math.exp(2.0 * mode.re * dt)
    else:
        rho, th = math.exp(mode.re * dt), mode.im * dt
        mag2 = (math.expm1(mode.re * dt) ** 2 + 4.0 * rho * math.sin(0.5 * th) ** 2) / dt ** 2
    return _pow(_factor_poly(r.real, r.imag, mag2), mode.mult)


def _markov_numerator(A: np.ndarray, B: np.ndarray, C: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Numerator (degree n-1) of ``C (xI - A)^{-1} B`` with ``den = det(xI - A)`` monic."""
    n = len(B)
    h = np.empty(n)
    v = B.astype(float).copy()
    for j in range(n):
        h[j] = C @ v
        v = A @ v
    return np.array([sum(den[t - j] * h[j] for j in range(t + 1)) for t in range(n)])


def _shift(m: int) -> np.ndarray:
    return np.eye(m, k=-1)


def _block_ab(root: complex | None, mult: int, rest: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Structured (A, B) of one factor: Jordan chain, real-Jordan pair chain, or companion."""
    if rest is not None:
        k = len(rest) - 1
        A = np.zeros((k, k))
        A[0, :] = -rest[1:]
        A[1:, :-1] += np.eye(k - 1)
        B = np.zeros(k)
        B[0] = 1.0
        return A, B
    if root.imag == 0:
        B = np.zeros(mult)
        B[0] = 1.0
        return root.real * np.eye(mult) + _shift(mult), B
    W = np.array([[root.real, root.imag], [-root.imag, root.real]])
    A = np.kron(np.eye(mult), W) + np.kron(_shift(mult), np.eye(2))
    B = np.zeros(2 * mult)
    B[1] = 1.0
    return A, B


def _block_output(A: np.ndarray, B: np.ndarray, den: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``C`` such that ``C (xI - A)^{-1} B = R / den`` (``den`` monic, ``deg R < deg den``)."""
    n = len(B)
    basis = np.array([_markov_numerator(A, B, e, den) for e in np.eye(n)])  # row k: state k's numerator
    c, _ = _solve(basis.T, _pad(R, n), "block output map")
    return c


def _realize_factored(num: np.ndarray, den_lead: float, modes: tuple[Mode, ...], rest: np.ndarray,
                      var: str, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, tuple[Block, ...]]:
    """Realise ``num / (den_lead * prod(mode factors) * rest)`` (``rest`` monic) block-diagonally."""
    factors = [_mode_factor(m, var, dt) for m in modes]
    pieces = factors + ([rest] if len(rest) > 1 else [])
    den = _mul(*pieces)
    N = len(den) - 1
    num = _trim(num) / den_lead
    if len(num) > N + 1:
        raise SynthesisError(f"controller is improper (numerator degree {len(num) - 1} > denominator degree {N})")
    D = float(num[0]) if len(num) == N + 1 else 0.0
    sp = _pad(_add(num, -D * den), N + 1)[1:] if N > 0 else np.zeros(0)
    bases = [_mul(*(f for j, f in enumerate(pieces) if j != i)) for i in range(len(pieces))]
    R, _ = _solve_combination(bases, [len(f) - 2 for f in pieces], sp, "partial-fraction split")
    As, Bs, Cs, blocks, k = [], [], [], [], 0
    for i, f in enumerate(pieces):
        if i < len(modes):
            A, B = _block_ab(_mode_root(modes[i], var, dt), modes[i].mult, None)
            mode = modes[i]
        else:
            A, B = _block_ab(None, 0, rest)
            mode = None
        As.append(A)
        Bs.append(B)
        Cs.append(_block_output(A, B, f, R[i]))
        blocks.append(Block(k, k + len(B), mode))
        k += len(B)
    A = _blkdiag(As)
    return A, np.concatenate(Bs) if Bs else np.zeros(0), np.concatenate(Cs) if Cs else np.zeros(0), D, tuple(blocks)


def _blkdiag(mats: list[np.ndarray]) -> np.ndarray:
    n = sum(len(m) for m in mats)
    out = np.zeros((n, n))
    k = 0
    for m in mats:
        out[k:k + len(m), k:k + len(m)] = m
        k += len(m)
    return out


def _split_denominator(den: np.ndarray, modes: tuple[Mode, ...] | None) -> tuple[tuple[Mode, ...], np.ndarray]:
    """Modes on the imaginary axis and the monic remainder of ``den``.

    With ``modes`` given they are divided out exactly; otherwise roots with
    ``|Re| <= CLUSTER_TOL * max(1, |root|)`` are detected as internal-model modes.
    """
    den = _trim(den) / _trim(den)[0]
    if modes is None:
        found = []
        roots = np.roots(den)
        for r in roots:
            tol = CLUSTER_TOL * max(1.0, abs(r))
            if abs(r.real) <= tol and r.imag >= -tol:
                im = 0.0 if abs(r.imag) <= tol else float(r.imag)
                found.append(Mode(0.0, im, 1))
        modes = ()
        for m in found:  # merge repeated roots into multiplicities
            for i, have in enumerate(modes):
                if abs(have.im - m.im) <= CLUSTER_TOL * max(1.0, m.im):
                    modes = modes[:i] + (have.with_mult(have.mult + 1),) + modes[i + 1:]
                    break
            else:
                modes = modes + (m,)
    im_poly = _modes_poly(modes)
    quot, rem = np.polydiv(den, im_poly)
    if np.max(np.abs(rem), initial=0.0) > 1e-9 * np.max(np.abs(den)):
        raise SynthesisError("controller denominator is not divisible by its internal model")
    rest = _trim(quot)
    rest_roots = np.roots(rest)
    for m in modes:
        if _count_near(m.root, rest_roots):
            raise SynthesisError(
                f"controller denominator has the internal-model root {m.label()} with extra "
                "multiplicity in qbar_c; choose other closed-loop poles")
    return modes, rest


def _controller_parts(controller: object, modes: tuple[Mode, ...] | None
                      ) -> tuple[np.ndarray, np.ndarray, tuple[Mode, ...], np.ndarray, np.ndarray | None]:
    """(num, den, modes, rest, design poles) of a design object or a transfer function."""
    if isinstance(controller, InternalModelDesign):
        den = _mul(controller.l, controller.qbar)
        return controller.pc, den, controller.modes, _trim(controller.qbar) / _trim(controller.qbar)[0], controller.poles
    if isinstance(controller, PidDesign):
        if controller.tf is None:
            raise SynthesisError("an ideal PID (no filter) is improper; realise pid.pi_controller and "
                                 "feed back the measured velocity with gain Kd")
        controller = controller.controller
    if not isinstance(controller, control.TransferFunction):
        raise SynthesisError(f"controller must be a control.TransferFunction or a design, got {type(controller).__name__}")
    if controller.ninputs != 1 or controller.noutputs != 1 or controller.dt not in (0, None):
        raise SynthesisError("controller must be a continuous SISO transfer function")
    num, den = (np.asarray(x[0][0], dtype=float) for x in control.tfdata(controller))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise SynthesisError("controller coefficients must be finite")
    modes, rest = _split_denominator(den, modes)
    return _trim(num), _trim(den), modes, rest, None


def realize(controller: object, *, modes: tuple[Mode, ...] | None = None) -> SisoRealization:
    """Continuous structured realisation of a controller.

    Args:
        controller: an :class:`InternalModelDesign`, a filtered
            :class:`PidDesign`, or a proper continuous SISO ``TransferFunction``.
        modes: the internal-model modes of a ``TransferFunction`` (default:
            detected as its denominator roots on the imaginary axis).
    """
    num, den, modes, rest, poles = _controller_parts(controller, modes)
    A, B, C, D, blocks = _realize_factored(num, den[0], modes, rest, "s", 0.0)
    return SisoRealization(A, B, C, D, 0.0, blocks, poles)


def _zoh_block(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n = len(B)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    E = expm(aug * dt)
    return E[:n, :n], E[:n, n]


def _exact_im_block(mode: Mode, dt: float, *, zoh: bool) -> np.ndarray:
    """Shift-form A of an internal-model block with exact eigenvalues e^{(re ± j im) dt}.

    The diagonal blocks are ``rho`` (real mode) or ``rho [[c, s], [-s, c]]``;
    the chain levels are coupled by ``exp(N T) - I`` (ZOH of the continuous
    chain, ``zoh=True``) or by ``T N`` (delta-operator chain).
    """
    rho, m = math.exp(mode.re * dt), mode.mult
    coupling = _exp_nilpotent(m, dt) if zoh else dt * _shift(m)
    if mode.im == 0:
        return rho * (np.eye(m) + coupling) if zoh else rho * np.eye(m) + coupling
    c, s = math.cos(mode.im * dt), math.sin(mode.im * dt)
    R = rho * np.array([[c, s], [-s, c]])
    return np.kron(np.eye(m), R) + np.kron(coupling, R if zoh else np.eye(2))


def _exp_nilpotent(m: int, dt: float) -> np.ndarray:
    """``expm(N dt) - I`` for the lower shift N (m x m)."""
    out = np.zeros((m, m))
    for k in range(1, m):
        out += np.eye(m, k=-k) * dt ** k / math.factorial(k)
    return out


def discretize(controller: object, dt: float = 1e-3, *, modes: tuple[Mode, ...] | None = None) -> SisoRealization:
    """Zero-order-hold discretisation with an exact discrete internal model.

    Each block is sampled with the matrix exponential; internal-model blocks
    get ``A_d`` in closed form (``exp((re I + N) T) = e^{re T} exp(N T)``,
    rotation blocks ``[[c, s], [-s, c]]``), so their eigenvalues are exactly
    ``1`` (with multiplicity) and ``e^{±j w T}``.

    Args:
        controller: a continuous :class:`SisoRealization`, or anything
            :func:`realize` accepts.
        dt: control period T [s], > 0.
        modes: forwarded to :func:`realize`.
    """
    dt = finite_float("dt", dt, error=SynthesisError, positive=True)
    cont = controller if isinstance(controller, SisoRealization) else realize(controller, modes=modes)
    if cont.dt:
        raise SynthesisError(f"controller is already discrete (dt={cont.dt})")
    _check_nyquist(tuple(b.mode for b in cont.blocks if b.mode is not None), dt)
    Ad = np.zeros_like(cont.A)
    Bd = np.zeros_like(cont.B)
    for b in cont.blocks:
        sl = slice(b.start, b.stop)
        Ad[sl, sl], Bd[sl] = _zoh_block(cont.A[sl, sl], cont.B[sl], dt)
        if b.mode is not None:
            Ad[sl, sl] = _exact_im_block(b.mode, dt, zoh=True)
    poles = None if cont.design_poles is None else np.exp(cont.design_poles * dt)
    return SisoRealization(Ad, Bd, cont.C.copy(), cont.D, dt, cont.blocks, poles)


def _check_nyquist(modes: tuple[Mode, ...], dt: float) -> None:
    for m in modes:
        if not m.im * dt < math.pi:
            raise SynthesisError(
                f"internal-model frequency {m.im:g} rad/s is at or above the Nyquist frequency "
                f"pi/dt = {math.pi / dt:g} rad/s for dt = {dt:g} s; reduce dt")


# --------------------------------------------------------------------------- direct discrete design


def _delta_plant(p: np.ndarray, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH-sampled plant ``p_w / q_w`` in the delta operator ``w = (z - 1)/T``.

    ``q_w`` has the roots ``(e^{s_i T} - 1)/T`` of the plant poles ``s_i``
    (exactly 0 for poles at 0) and leading coefficient ``lc(q)``.
    """
    A, B, C, D = _plant_ss(p, q)
    A_w, B_w = _delta_matrices(A, B, dt)
    q_roots = np.roots(q)
    w_roots = np.array([_mode_root(Mode(r.real, abs(r.imag), 1), "w", dt) for r in q_roots])
    w_roots = np.where(q_roots.imag < 0, w_roots.conjugate(), w_roots)
    den = _real_poly(w_roots)
    num = _add(D * den, _markov_numerator(A_w, B_w, C, den))
    return q[0] * _trim(num), q[0] * den


def _plant_ss(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Controllable canonical form of ``p/q`` (monic-normalised)."""
    qn = q / q[0]
    n = len(q) - 1
    pn = _pad(p / q[0], n + 1)
    D = float(pn[0])
    sp = pn[1:] - D * qn[1:]
    A, B = _block_ab(None, 0, qn)
    C = _block_output(A, B, qn, sp)
    return A, B, C, D


def _delta_matrices(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``A_w = A Psi``, ``B_w = Psi B`` with ``T Psi = int_0^T e^{A t} dt`` (no cancellation)."""
    n = len(B)
    aug = np.zeros((2 * n, 2 * n))
    aug[:n, :n] = A
    aug[:n, n:] = np.eye(n)
    psi = expm(aug * dt)[:n, n:] / dt
    return A @ psi, psi @ B


@dataclass(frozen=True, eq=False)
class DiscreteInternalModelDesign:
    """Result of :func:`discrete_internal_model_design`; polynomials in ``w = (z - 1)/T``.

    Attributes:
        plant: the continuous plant.
        dt: sample period [s].
        p, q: ZOH-sampled plant numerator and denominator in w.
        l: discrete internal model in w (roots ``(e^{lambda T} - 1)/T``).
        qbar, pc: controller denominator remainder and numerator in w.
        delta: closed-loop characteristic polynomial in w.
        modes: s-plane generator modes of l.
        poles: design closed-loop poles in z.
        controller: shift-form :class:`SisoRealization` (exact internal model).
        condition: condition number of the scaled Sylvester matrix.
    """

    plant: control.TransferFunction
    dt: float
    p: np.ndarray
    q: np.ndarray
    l: np.ndarray
    qbar: np.ndarray
    pc: np.ndarray
    delta: np.ndarray
    modes: tuple[Mode, ...]
    poles: np.ndarray
    controller: SisoRealization
    condition: float

    @property
    def tf(self) -> control.TransferFunction:
        """The controller as a discrete ``TransferFunction`` in z."""
        return self.controller.to_tf()

    def report(self, **kwargs) -> dict:
        """:func:`discrete_loop_report` of the plant and this controller."""
        return discrete_loop_report(self.plant, self.controller, **kwargs)


def discrete_internal_model_design(plant: control.TransferFunction, *, dt: float = 1e-3,
                                   reference: object = None, disturbance: object = None,
                                   poles: object = None, z_poles: object = None
                                   ) -> DiscreteInternalModelDesign:
    """Internal-model controller designed directly for the ZOH-sampled plant.

    Solves ``p_d N + q_d l_d qbar = Delta_d`` (degrees as in continuous time)
    in the delta operator and realises ``C(z) = N / (l_d qbar)`` with exact
    discrete internal-model blocks.  The sampled closed loop has exactly the
    characteristic roots ``z_i`` (up to rounding).

    Args:
        plant: continuous SISO plant, strictly proper or proper.
        dt: control period T [s].
        reference, disturbance: generator specs (:func:`generator_modes`);
            frequencies must be below ``pi / dt``.
        poles: s-plane closed-loop poles mapped by ``z = e^{s T}`` (a list, or
            one real number for all).
        z_poles: alternatively the z-plane poles (``|z| < 1``).

    ``Delta_w = lc(q) * prod(w - w_i)`` with ``w_i = (z_i - 1)/T``, the same
    leading-coefficient convention as :func:`internal_model_design`.

    Raises:
        SynthesisError: as :func:`internal_model_design`, plus aliasing.
    """
    dt = finite_float("dt", dt, error=SynthesisError, positive=True)
    p_s, q_s = _plant_polys(plant)
    if len(q_s) < 2:
        raise SynthesisError("plant must have at least one pole (deg q >= 1)")
    p, q = _delta_plant(p_s, q_s, dt)
    _check_nyquist(generator_modes(reference, name="reference")
                   + generator_modes(disturbance, name="disturbance"), dt)
    modes = _internal_model_modes(np.roots(p), np.roots(q), reference, disturbance,
                                  lambda m: _mode_root(m, "w", dt), " of the sampled plant")
    l = _mul(*(_mode_factor(m, "w", dt) for m in modes))
    count = 2 * (len(q) - 1) + len(l) - 2
    if (poles is None) == (z_poles is None):
        raise SynthesisError(f"give exactly one of poles= (s-plane) or z_poles= (here {count} of them)")
    if poles is not None:
        s = _pole_array(poles, count, name="poles", discrete=False)
        z = np.exp(s * dt)
        w = np.array([_mode_root(Mode(x.real, abs(x.imag), 1), "w", dt) for x in s])
        w = np.where(s.imag < 0, w.conjugate(), w)
    else:
        z = _pole_array(z_poles, count, name="z_poles", discrete=True)
        w = (z - 1.0) / dt
    delta = q[0] * _real_poly(w)
    pc, qbar, cond = _diophantine(p, _mul(q, l), len(q) - 2, delta)
    rest = _trim(qbar) / _trim(qbar)[0]
    for m in modes:
        if _count_near(_mode_root(m, "w", dt), np.roots(rest)):
            raise SynthesisError(f"qbar_c has the internal-model root {m.label()} (sampled); choose other poles")
    A_w, B_w, C, D, blocks = _realize_factored(pc, _trim(qbar)[0], modes, rest, "w", dt)
    A, B = _delta_to_shift(A_w, B_w, blocks, dt)
    ctrl = SisoRealization(A, B, C, D, dt, blocks, z)
    return DiscreteInternalModelDesign(plant, dt, p, q, l, _trim(qbar), _trim(pc), delta, modes, z, ctrl, cond)


def _delta_to_shift(A_w: np.ndarray, B_w: np.ndarray, blocks: tuple[Block, ...], dt: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``A = I + T A_w``, ``B = T B_w``, internal-model blocks set exactly."""
    A = np.eye(len(B_w)) + dt * A_w
    for b in blocks:
        if b.mode is not None:
            sl = slice(b.start, b.stop)
            A[sl, sl] = _exact_im_block(b.mode, dt, zoh=False)
    return A, dt * B_w


# --------------------------------------------------------------------------- discrete loop analysis


def discrete_loop_report(plant: control.TransferFunction, controller: SisoRealization, *,
                         design_poles: npt.ArrayLike | None = None, velocity_gain: float = 0.0,
                         rtol: float = DEFAULT_POLE_RTOL, warn: bool = True,
                         stacklevel: int = 2) -> dict:
    """Closed-loop poles of a discrete controller with the ZOH-sampled plant.

    The loop is ``u_k = C x_k + D e_k - Kv v_k`` with ``e_k = r_k - y(kT)``,
    ``v_k = dy/dt(kT)`` (``velocity_gain`` Kv, for PID with velocity
    feedback) and ``u`` held over each period.  Eigenvalues are computed in
    delta form ``(A_cl - I)/T`` (exact subtraction), which keeps clustered
    poles near ``z = 1`` as accurate as the continuous problem.

    A pole's *deviation* is ``|z_i - z_design| / (1 - |z_design|)`` (matched by
    assignment): the distance moved relative to the design's distance from
    the unit circle; for ``z = e^{sT}`` with small ``T`` it is the relative
    change of ``s``.  Warns (:class:`DiscretizationWarning`) when any pole has
    ``|z| >= 1`` or the largest deviation exceeds ``rtol``.

    Args:
        plant: continuous strictly proper SISO plant.
        controller: discrete :class:`SisoRealization`.
        design_poles: intended z-plane poles (default ``controller.design_poles``).
        velocity_gain: Kv [N m s/rad]; requires relative degree >= 2.
        rtol: tolerance on the largest deviation.
        warn: emit the warning (else only report ``ok``).
        stacklevel: forwarded to ``warnings.warn``.

    Returns:
        dict: ``poles`` (z, sorted by modulus), ``design_poles``, ``max_deviation``
        (relative, as above; ``nan`` without design poles), ``max_abs_deviation``
        (in z), ``spectral_radius``, ``stable`` and ``ok`` (bools).
    """
    if not isinstance(controller, SisoRealization) or not controller.dt:
        raise SynthesisError("controller must be a discrete SisoRealization (see discretize)")
    dt = controller.dt
    p, q = _plant_polys(plant, check_coprime=False)
    if len(p) >= len(q):
        raise SynthesisError("discrete_loop_report needs a strictly proper plant")
    Ap, Bp, Cp, _ = _plant_ss(p, q)
    Ap_w, Bp_w = _delta_matrices(Ap, Bp, dt)
    kv = finite_float("velocity_gain", velocity_gain, error=SynthesisError)
    if kv and len(q) - len(p) < 2:
        raise SynthesisError("velocity feedback needs a plant of relative degree >= 2")
    n = controller.n_states
    Ac_w = (controller.A - np.eye(n)) / dt
    Bc_w = controller.B / dt
    feedback = controller.D * Cp + kv * (Cp @ Ap)
    top = np.hstack([Ap_w - np.outer(Bp_w, feedback), np.outer(Bp_w, controller.C)])
    bottom = np.hstack([-np.outer(Bc_w, Cp), Ac_w])
    z = 1.0 + dt * np.linalg.eigvals(np.vstack([top, bottom]))
    z = z[np.argsort(np.abs(z))]
    zd = controller.design_poles if design_poles is None else np.asarray(design_poles, dtype=complex)
    out = {"poles": z, "design_poles": zd, "spectral_radius": float(np.max(np.abs(z), initial=0.0)),
           "stable": bool(np.all(np.abs(z) < 1)), "max_deviation": math.nan, "max_abs_deviation": math.nan}
    if zd is not None:
        if len(zd) != len(z):
            raise SynthesisError(f"design_poles: the loop has {len(z)} poles, got {len(zd)}")
        rows, cols = linear_sum_assignment(np.abs(z[:, None] - zd[None, :]))
        dz = np.abs(z[rows] - zd[cols])
        out["max_abs_deviation"] = float(np.max(dz, initial=0.0))
        out["max_deviation"] = float(np.max(dz / np.maximum(1.0 - np.abs(zd[cols]), 1e-300), initial=0.0))
    out["ok"] = out["stable"] and not out["max_deviation"] > rtol
    if warn and not out["ok"]:
        warnings.warn(
            f"sampled closed loop (dt={dt:g} s) strays from the design: spectral radius "
            f"{out['spectral_radius']:.6f}, largest pole deviation {out['max_deviation']:.3g} of the "
            f"distance to the unit circle (tolerance {rtol:g})"
            + ("" if out["stable"] else "; the sampled loop is UNSTABLE"),
            DiscretizationWarning, stacklevel=stacklevel)
    return out
