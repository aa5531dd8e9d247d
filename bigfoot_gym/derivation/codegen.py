"""Turn the symbolic model into numba kernels (``bigfoot_gym/_generated/kernels.py``).

Run ``python -m bigfoot_gym.derivation`` to regenerate. Each kernel is an allocation-free
``@njit(cache=True)`` function that writes into arrays the caller owns. The header of the
generated file records a hash of the derivation sources; ``tests/test_generated.py`` fails
when the generated file is stale and compares every kernel with ``sympy.lambdify``.

Argument conventions of the kernels:

* ``q``  (7,): θ1, θ2, φ, ψ, X, Y, Z (rad, m; X, Y, Z = shaft centre D, platform frame)
* ``qd`` (7,): their rates (rad/s, m/s)
* ``p``: ``BigFootParams.to_array()``; ``beta``: slope (rad); ``b`` (3,): k_m·P_m·j_m (N·m)
* ``state``: contact state 0..3 = a, b, c, d
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from bigfoot_gym.derivation import model as sym
from bigfoot_gym.model.params import PARAM_NAMES

GENERATED = Path(__file__).resolve().parent.parent / "_generated" / "kernels.py"
SOURCES = (Path(sym.__file__), Path(__file__))

Q_NAMES = ("th1", "th2", "phi", "psi", "X", "Y", "Z")
QD_NAMES = ("dth1", "dth2", "dphi", "dpsi", "dX", "dY", "dZ")


@dataclass(frozen=True)
class KernelSpec:
    """One generated function: its name, arguments and the sympy matrix it evaluates.

    ``kind`` is "array" (writes ``out`` with the shape of ``expr``), "scalar" (returns a
    float) or "tuple" (returns the entries, row-major, as a tuple of floats). ``args`` names
    the arguments in order: the arrays ``q``, ``qd``, ``p``, ``b`` or scalar symbols by
    name; the dispatcher kernels over the contact state are written separately.
    """

    name: str
    args: tuple[str, ...]
    expr: sp.Matrix
    kind: str = "array"


def source_hash() -> str:
    """SHA-256 over the derivation sources; stored in the generated file's header."""
    h = hashlib.sha256()
    for path in SOURCES:
        h.update(path.read_bytes())
    return h.hexdigest()


def kernel_specs(d: sym.Derivation | None = None) -> list[KernelSpec]:
    """The list of kernels, each with the expression it must reproduce."""
    if d is None:
        d = sym.derive()
    specs = [
        KernelSpec("mass_matrix", ("q", "p"), d.mass_matrix),
        KernelSpec("bias", ("q", "qd", "p", "beta"), d.bias),
        KernelSpec("kinetic_energy", ("q", "qd", "p"), sp.Matrix([d.kinetic_energy]), "scalar"),
        KernelSpec(
            "potential_energy", ("q", "p", "beta"), sp.Matrix([d.potential_energy]), "scalar"
        ),
        KernelSpec("com_position", ("q", "p"), d.com),
        KernelSpec("com_jacobian", ("q", "p"), d.com_jacobian),
        KernelSpec("com_bias", ("q", "qd", "p"), d.com_bias),
        KernelSpec("mag_force", ("q", "b"), d.mag_force),
        # the two nonzero components (on φ and ψ) as a tuple of scalars, for the hot loop
        KernelSpec(
            "mag_torque",
            ("phi", "psi", "bx", "by", "bz"),
            sp.Matrix([d.mag_force[2], d.mag_force[3]]),
            "tuple",
        ),
        KernelSpec("field_space_to_platform", ("beta",), d.field_space_to_platform),
        KernelSpec("ds_map", ("q", "p"), d.ds_map),
        KernelSpec("ds_bias", ("q", "qd", "p"), d.ds_bias),
    ]
    for s in sym.STATE_NAMES:
        specs += [
            KernelSpec(f"stance_map_{s}", ("q", "p"), d.stance_map[s]),
            KernelSpec(f"stance_bias_{s}", ("q", "qd", "p"), d.stance_bias[s]),
            KernelSpec(f"contact_offset_{s}", ("q", "p"), d.contact_offset[s]),
            KernelSpec(f"height_{s}", ("q", "p"), sp.Matrix([d.height[s]]), "scalar"),
            KernelSpec(f"contact_jacobian_{s}", ("q", "p"), d.contact_jacobian[s]),
            KernelSpec(f"contact_jdot_{s}", ("q", "qd", "p"), d.contact_jdot[s]),
        ]
    for s in sym.OUTER_EDGES:
        specs.append(
            KernelSpec(
                f"tip_margin_{s}", ("q", "p", "beta"), sp.Matrix([d.tip_margin[s]]), "scalar"
            )
        )
    return specs


class _Printer(PythonCodePrinter):
    """Python for numba: plain ``math`` calls, integer powers as products, float fractions.

    A fraction prints as a float literal (``0.5``: the same double as ``1/2``, with no
    division to compile).
    """

    def _print_Rational(self, expr):
        if expr.q == 1:
            return str(expr.p)
        return repr(float(expr))

    def _print_Pow(self, expr, rational=False):
        base, e = expr.as_base_exp()
        if e.is_Integer and 2 <= int(e) <= 4:
            b = self.parenthesize(base, 100)
            return "*".join([b] * int(e))
        if e == sp.Rational(1, 2):
            return f"math.sqrt({self._print(base)})"
        if e.is_Integer and -4 <= int(e) <= -1:
            b = self.parenthesize(base, 100)
            return "1.0/(" + "*".join([b] * (-int(e))) + ")"
        return super()._print_Pow(expr, rational=rational)


_H = sp.Symbol("H", positive=True)


def _arg_bindings(args: tuple[str, ...], used: set[str]) -> list[str]:
    lines = []
    if "q" in args:
        lines += [f"{n} = q[{i}]" for i, n in enumerate(Q_NAMES) if n in used]
    if "qd" in args:
        lines += [f"{n} = qd[{i}]" for i, n in enumerate(QD_NAMES) if n in used]
    if "p" in args:
        if "H" in used:
            used = used | {"H_B", "L"}
        lines += [f"{n} = p[{i}]" for i, n in enumerate(PARAM_NAMES) if n in used]
        if "H" in used:
            lines.append("H = math.sqrt(H_B*H_B - L*L)")
    if "b" in args:
        lines += [f"{n} = b[{i}]" for i, n in enumerate(("bx", "by", "bz")) if n in used]
    return lines


def _render(spec: KernelSpec, printer: _Printer) -> str:
    expr = spec.expr.subs(sp.sqrt(sym.H_B**2 - sym.L**2), _H)
    entries = [(i, j, expr[i, j]) for i in range(expr.rows) for j in range(expr.cols)]
    nonzero = [(i, j, e) for i, j, e in entries if e != 0]
    reps, reduced = sp.cse([e for _, _, e in nonzero], optimizations="basic")
    used = set()
    for e in [r for _, r in reps] + list(reduced):
        used |= {s.name for s in e.free_symbols}
    sig = list(spec.args) + (["out"] if spec.kind == "array" else [])
    body = _arg_bindings(spec.args, used)
    body += [f"{s} = {printer.doprint(r)}" for s, r in reps]
    if spec.kind == "tuple":
        flat = [printer.doprint(r) for r in reduced]
        values = iter(flat)
        items = [next(values) if e != 0 else "0.0" for _, _, e in entries]
        body.append(f"return ({', '.join(items)},)")
    elif spec.kind == "array":
        is_vec = expr.cols == 1
        if len(nonzero) < len(entries):
            body.append("out[:] = 0.0" if is_vec else "out[:, :] = 0.0")
        for (i, j, _), r in zip(nonzero, reduced, strict=True):
            target = f"out[{i}]" if is_vec else f"out[{i}, {j}]"
            body.append(f"{target} = {printer.doprint(r)}")
    else:
        body.append(f"return {printer.doprint(reduced[0]) if reduced else '0.0'}")
    shape = f"{expr.rows}" if expr.cols == 1 else f"{expr.rows}x{expr.cols}"
    doc = f'    """Generated: {spec.name} ({shape if spec.kind != "scalar" else "scalar"})."""'
    lines = ["@njit(cache=True)", f"def {spec.name}({', '.join(sig)}):", doc]
    lines += ["    " + ln for ln in body]
    return "\n".join(lines) + "\n"


def _dispatcher(name: str, args: tuple[str, ...], kind: str) -> str:
    sig = ["state", *args] + (["out"] if kind == "array" else [])
    call_args = ", ".join(list(args) + (["out"] if kind == "array" else []))
    lines = ["@njit(cache=True)", f"def {name}({', '.join(sig)}):"]
    lines.append(f'    """Generated: {name} for contact state 0..3 (a, b, c, d)."""')
    for k, s in enumerate(sym.STATE_NAMES):
        kw = "if" if k == 0 else "elif"
        ret = "return " if kind == "scalar" else ""
        lines.append(f"    {kw} state == {k}:")
        lines.append(f"        {ret}{name}_{s}({call_args})")
    if kind == "scalar":
        lines.append("    return math.nan")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Fused right-hand sides: per contact state, straight-line functions that evaluate M, h, B and
# Ḃu, form Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃu) and solve it with an unrolled LDLᵀ factorisation,
# all in local scalars (no array traffic in the hot loop).
#
# M(q) and h(q, q̇) do not depend on the contact state (X, Y, Z are cyclic and enter the
# velocities only through Ẋ, Ẏ, Ż, with constant coefficients, so h involves only the angles
# and their rates). One kernel, `mass_bias`, evaluates them for the four single-support
# states, from the sines and cosines of φ and ψ that the state's kernel computes once; each
# state adds its own B and Ḃu, in `sys_<state>` (the linear system, unsolved) and in
# `dyn_<state>` (solved). Double support evaluates its own M and h, simpler at φ = 0.
# ---------------------------------------------------------------------------------------------
FUSED_ARGS = (
    "th1",
    "th2",
    "phi",
    "psi",
    "dth1",
    "dth2",
    "dphi",
    "dpsi",
    "p",
    "beta",
    "Q0",
    "Q1",
    "Q2",
    "Q3",
)
MASS_BIAS_ARGS = (
    "th1",
    "th2",
    "c_phi",
    "s_phi",
    "c_psi",
    "s_psi",
    "dth1",
    "dth2",
    "dphi",
    "dpsi",
    "p",
    "beta",
)
_TRIG = {
    sp.cos(sym.phi): sp.Symbol("c_phi", real=True),
    sp.sin(sym.phi): sp.Symbol("s_phi", real=True),
    sp.cos(sym.psi): sp.Symbol("c_psi", real=True),
    sp.sin(sym.psi): sp.Symbol("s_psi", real=True),
}
_TRIG_LINES = [f"{s.name} = math.{type(f).__name__}({f.args[0].name})" for f, s in _TRIG.items()]


def _prepared(e) -> sp.Expr:
    """An expression with H named and the sines and cosines of φ, ψ as symbols."""
    return sp.sympify(e).subs(sp.sqrt(sym.H_B**2 - sym.L**2), _H).xreplace(_TRIG)


def _straight_line(named, printer: _Printer, allowed: set[str]) -> tuple[list[str], set[str]]:
    """Assignments ``name = expr`` for ``named`` after common-subexpression elimination.

    Returns the lines (temporaries first) and the names they read. Fails when an expression
    reads a symbol outside ``allowed`` or the parameters.
    """
    exprs = [_prepared(e) for _, e in named]
    reps, reduced = sp.cse(exprs, optimizations="basic", symbols=sp.numbered_symbols("x"))
    used = set()
    for e in [r for _, r in reps] + list(reduced):
        used |= {s.name for s in e.free_symbols}
    temps = {s.name for s, _ in reps}
    stray = used - temps - allowed - set(PARAM_NAMES) - {"H"}
    if stray:
        raise ValueError(f"unexpected symbols {sorted(stray)} in {[n for n, _ in named]}")
    lines = [f"{s} = {printer.doprint(r)}" for s, r in reps]
    lines += [f"{nm} = {printer.doprint(r)}" for (nm, _), r in zip(named, reduced, strict=True)]
    return lines, used


def _param_lines(used: set[str]) -> list[str]:
    """Bindings of the parameters read (and of H = sqrt(H_B² − L²) when it is read)."""
    if "H" in used:
        used = used | {"H_B", "L"}
    lines = [f"{nm} = p[{i}]" for i, nm in enumerate(PARAM_NAMES) if nm in used]
    if "H" in used:
        lines.append("H = math.sqrt(H_B*H_B - L*L)")
    return lines


def _def(name: str, args, doc: str, body: list[str]) -> str:
    lines = ["@njit(cache=True)", f"def {name}({', '.join(args)}):", f'    """{doc}"""']
    return "\n".join(lines + ["    " + ln for ln in body]) + "\n"


def _mass_bias_names(d: sym.Derivation, subs: dict | None = None) -> list[tuple[str, sp.Expr]]:
    """The nonzero entries of M (upper triangle, row by row) and of h, named M_i_j and h_i.

    ``subs`` is applied first (double support: φ = 0, φ̇ = 0, ψ̇ from the wheels' speeds).
    """
    M, h = d.mass_matrix, d.bias
    if subs:
        M, h = M.subs(subs), h.subs(subs)
    named = [(f"M_{i}_{j}", M[i, j]) for i in range(7) for j in range(i, 7) if M[i, j] != 0]
    return named + [(f"h_{i}", h[i]) for i in range(7) if h[i] != 0]


def _render_mass_bias(d: sym.Derivation, printer: _Printer) -> str:
    named = _mass_bias_names(d)
    allowed = set(MASS_BIAS_ARGS) - {"p"}
    lines, used = _straight_line(named, printer, allowed)
    body = _param_lines(used) + lines
    body.append("return (" + ", ".join(nm for nm, _ in named) + ",)")
    doc = (
        "Generated: M (upper triangle, nonzero entries, row by row) and h (nonzero entries) "
        "as a tuple, from the angles' sines and cosines and the angular rates."
    )
    return _def("mass_bias", MASS_BIAS_ARGS, doc, body)


def _render_free_mass_bias(d: sym.Derivation) -> str:
    """`free_mass_bias(q, qd, p, beta, M, h)`: the full M (7 x 7) and h (7) from `mass_bias`.

    Flight and sliding need the whole floating base's M and h; they take them from the
    kernel that the single-support states share rather than from separate M and h kernels.
    """
    named = _mass_bias_names(d)
    body = [f"{nm} = q[{i}]" for i, nm in enumerate(("th1", "th2", "phi", "psi"))]
    body += [f"{nm} = qd[{i}]" for i, nm in enumerate(("dth1", "dth2", "dphi", "dpsi"))]
    body += _TRIG_LINES
    body.append(
        ", ".join(nm for nm, _ in named) + " = mass_bias(" + ", ".join(MASS_BIAS_ARGS) + ")"
    )
    have = {nm for nm, _ in named}
    for i in range(7):
        for j in range(7):
            a, b = min(i, j), max(i, j)
            body.append(f"M[{i}, {j}] = {f'M_{a}_{b}' if f'M_{a}_{b}' in have else '0.0'}")
    for i in range(7):
        body.append(f"h[{i}] = {f'h_{i}' if f'h_{i}' in have else '0.0'}")
    doc = (
        "Generated: the full mass matrix M (7 x 7) and bias h (7) of the floating base at "
        "(q, q̇), into M and h (from `mass_bias`)."
    )
    return _def("free_mass_bias", ("q", "qd", "p", "beta", "M", "h"), doc, body)


def _constraint_map(d: sym.Derivation, state: str):
    """B (7 x n) with named symbols for its non-constant entries, those entries, Ḃu (7), u.

    Entries that vanish identically (once expanded) are zeros of B and Ḃu.
    """
    if state == "ds":
        u = [sym.dth1, sym.dth2]
        full = d.ds_map
        bu = list(d.ds_bias)
        label = "B_{i}_{a}"
        rows = range(7)
    else:
        u = list(sym.U4)
        full = sp.zeros(7, 4)
        for a in range(4):
            full[a, a] = 1
        full[4:, :] = d.stance_map[state]
        bu = [0, 0, 0, 0, *d.stance_bias[state]]
        label = "V_{k}_{a}"
        rows = range(4, 7)
    bu = [0 if sp.expand(_prepared(e)) == 0 else e for e in bu]
    Bmat = sp.Matrix(full)
    entries = []
    for i in rows:
        for a in range(len(u)):
            e = full[i, a]
            if sp.expand(_prepared(e)) == 0:
                Bmat[i, a] = 0
                continue
            if e.is_number:
                continue
            name = sp.Symbol(label.format(i=i, k=i - 4, a=a))
            entries.append((name.name, e))
            Bmat[i, a] = name
    return Bmat, entries, bu, u


def _assembly(Bmat, n: int, have: set[str]) -> list[str]:
    """Lines for r = Q − h − M Ḃu, f = Bᵀ r, MB = M B and the upper triangle of A = Bᵀ M B."""

    def Mij(i, j):
        a, b = (i, j) if i <= j else (j, i)
        return f"M_{a}_{b}" if f"M_{a}_{b}" in have else None

    def Bentry(i, a):
        e = Bmat[i, a]
        return None if e == 0 else str(e)

    body = []
    Q = ["Q0", "Q1", "Q2", "Q3", None, None, None]
    for i in range(7):
        parts = []
        if Q[i]:
            parts.append(Q[i])
        if f"h_{i}" in have:
            parts.append(f"-h_{i}")
        for j in range(7):
            if f"bu_{j}" in have and Mij(i, j):
                parts.append(f"-{Mij(i, j)}*bu_{j}")
        body.append(f"r_{i} = {' + '.join(parts) if parts else '0.0'}".replace("+ -", "- "))
    for a in range(n):
        parts = []
        for i in range(7):
            be = Bentry(i, a)
            if be is None:
                continue
            parts.append(f"r_{i}" if be == "1" else f"({be})*r_{i}")
        body.append(f"f_{a} = {' + '.join(parts) if parts else '0.0'}")
    for i in range(7):
        for a in range(n):
            parts = []
            for j in range(7):
                be = Bentry(j, a)
                m = Mij(i, j)
                if be is None or m is None:
                    continue
                parts.append(m if be == "1" else f"{m}*({be})")
            body.append(f"MB_{i}_{a} = {' + '.join(parts) if parts else '0.0'}")
    for a in range(n):
        for c in range(a, n):
            parts = []
            for i in range(7):
                be = Bentry(i, a)
                if be is None:
                    continue
                parts.append(f"MB_{i}_{c}" if be == "1" else f"({be})*MB_{i}_{c}")
            body.append(f"A_{a}_{c} = {' + '.join(parts)}")
    return body


def _ldl_solve(n: int, A, f, fail: str) -> list[str]:
    """Unrolled A = L D Lᵀ (unit lower L) and the solves for ud_0..ud_{n-1}.

    ``A(a, c)`` and ``f(a)`` give the expressions of the upper triangle and the right-hand
    side; ``fail`` is the statement run when A is not positive definite (a pivot ≤ 0). One
    division per pivot and no square root keep the dependency chain short.
    """
    body = []
    for j in range(n):
        s = A(j, j) + "".join(f" - L_{j}_{k}*E_{j}_{k}" for k in range(j))
        body += [f"D_{j} = {s}", f"if not D_{j} > 0.0:", f"    {fail}", f"R_{j} = 1.0/D_{j}"]
        for i in range(j + 1, n):
            s = A(j, i) + "".join(f" - L_{i}_{k}*E_{j}_{k}" for k in range(j))
            body.append(f"E_{i}_{j} = {s}")
            body.append(f"L_{i}_{j} = E_{i}_{j}*R_{j}")
    for i in range(n):
        s = f(i) + "".join(f" - L_{i}_{k}*z_{k}" for k in range(i))
        body.append(f"z_{i} = {s}")
    for i in range(n - 1, -1, -1):
        s = f"z_{i}*R_{i}" + "".join(f" - L_{k}_{i}*ud_{k}" for k in range(i + 1, n))
        body.append(f"ud_{i} = {s}")
    return body


def _mass_bias_call(d: sym.Derivation) -> str:
    names = ", ".join(nm for nm, _ in _mass_bias_names(d))
    return f"{names} = mass_bias({', '.join(MASS_BIAS_ARGS)})"


def _stance_parts(d: sym.Derivation, state: str, printer: _Printer):
    """Body lines up to A and f, B, the names defined, and the X, Y, Z rows of q̇.

    Single support calls `mass_bias`; double support, whose M and h simplify at φ = 0,
    evaluates its own, in one common-subexpression pass with its B and Ḃu.
    """
    Bmat, entries, bu, u = _constraint_map(d, state)
    named = entries + [(f"bu_{i}", e) for i, e in enumerate(bu) if e != 0]
    allowed = {s.name for s in (*sym.ANGLES, *sym.U4)} | {s.name for s in _TRIG.values()}
    if state == "ds":
        dpsi = sum((d.ds_map[3, a] * u[a] for a in range(2)), sp.S.Zero)
        mass_bias = _mass_bias_names(d, {sym.phi: 0, sym.dphi: 0, sym.dpsi: dpsi})
        named += mass_bias
        allowed |= {sym.beta.name}
    lines, used = _straight_line(named, printer, allowed)
    body = _param_lines(used)
    body += [ln for ln in _TRIG_LINES if ln.split(" = ")[0] in used or state != "ds"]
    body += lines
    have = {nm for nm, _ in named}
    if state == "ds":
        qd3 = " + ".join(f"{Bmat[3, a]}*{u[a].name}" for a in range(2) if Bmat[3, a] != 0)
        body.append(f"qd_3 = {qd3}")
    else:
        have |= {nm for nm, _ in _mass_bias_names(d)}
        body.append(_mass_bias_call(d))
    body += _assembly(Bmat, len(u), have)

    def bentry(i, a):
        e = Bmat[i, a]
        return None if e == 0 else str(e)

    qd = []
    for i in (4, 5, 6):
        parts = [f"({bentry(i, a)})*{u[a].name}" for a in range(len(u)) if bentry(i, a)]
        qd.append(f"qd_{i} = {' + '.join(parts) if parts else '0.0'}")
    return body, Bmat, have, u, qd


def _render_system(d: sym.Derivation, state: str, printer: _Printer) -> str:
    """`sys_<state>`: the reduced system A u̇ = f of a contact state, unsolved.

    Single support (u of size 4) returns the rows of Ẍ, Ÿ, Z̈; double support (u = (θ̇1,
    θ̇2)) also the row of ψ̈ and ψ̇, which follow from the wheels' speeds there.
    """
    body, Bmat, have, u, qd = _stance_parts(d, state, printer)
    n = len(u)
    rows = (3, 4, 5, 6) if state == "ds" else (4, 5, 6)
    body += qd
    items = [f"A_{a}_{c}" for a in range(n) for c in range(a, n)]
    items += [f"f_{a}" for a in range(n)]
    for i in rows:
        items.append(f"bu_{i}" if f"bu_{i}" in have else "0.0")
        items += [str(Bmat[i, a]) if Bmat[i, a] != 0 else "0.0" for a in range(n)]
    items += [f"qd_{i}" for i in rows]
    body.append("return (" + ", ".join(items) + ",)")
    if state == "ds":
        doc = (
            "Generated: the reduced system A u̇ = f in state ds (u = (θ̇1, θ̇2)), unsolved. "
            "Returns (A upper triangle row by row (3), f (2), for ψ̈, Ẍ, Ÿ, Z̈: Ḃu and the "
            "row of B (3 each), ψ̇, Ẋ, Ẏ, Ż)."
        )
    else:
        doc = (
            f"Generated: the reduced system A u̇ = f in state {state}, unsolved. Returns "
            "(A upper triangle row by row (10), f (4), for Ẍ, Ÿ, Z̈: Ḃu and the row of B "
            "(5 each), Ẋ, Ẏ, Ż)."
        )
    return _def(f"sys_{state}", FUSED_ARGS, doc, body)


def _render_dynamics(d: sym.Derivation, state: str, printer: _Printer) -> str:
    """`dyn_<state>`: the reduced system of the state solved for q̈ (LDLᵀ, unrolled)."""
    body, Bmat, have, u, qd = _stance_parts(d, state, printer)
    n = len(u)
    body += _ldl_solve(n, lambda a, c: f"A_{a}_{c}", lambda a: f"f_{a}", "return (0.0,) * 12")
    for i in range(7):
        parts = [f"bu_{i}"] if f"bu_{i}" in have else []
        for a in range(n):
            e = Bmat[i, a]
            if e != 0:
                parts.append(f"ud_{a}" if e == 1 else f"({e})*ud_{a}")
        body.append(f"qdd_{i} = {' + '.join(parts) if parts else '0.0'}")
    body += qd
    outs = ["1.0"] + [f"qdd_{i}" for i in range(4)] + ["qd_4", "qd_5", "qd_6"]
    outs += ["qdd_4", "qdd_5", "qdd_6"]
    if state == "ds":
        outs.append("qd_3")
    else:
        outs.append("dpsi")
    body.append("return " + ", ".join(outs))
    doc = (
        f"Generated: reduced dynamics in state {state}. Returns (ok, θ̈1, θ̈2, φ̈, ψ̈, "
        "Ẋ, Ẏ, Ż, Ẍ, Ÿ, Z̈, ψ̇)."
    )
    return _def(f"dyn_{state}", FUSED_ARGS, doc, body)


def _fused_dispatcher() -> str:
    args = ", ".join(FUSED_ARGS)
    lines = ["@njit(cache=True)", f"def dyn(state, {args}):"]
    lines.append('    """Generated: reduced dynamics for contact state 0..6 (a..f, ds)."""')
    for k, s in enumerate((*sym.STATE_NAMES, "ds")):
        kw = "if" if k == 0 else "elif"
        lines.append(f"    {kw} state == {k}:")
        lines.append(f"        return dyn_{s}({args})")
    lines.append(f"    return dyn_a({args})")
    lines += ["", "", "@njit(cache=True)", f"def sys(state, {args}):"]
    lines.append('    """Generated: the unsolved reduced system for contact state 0..5 (a..f)."""')
    for k, s in enumerate(sym.STATE_NAMES):
        kw = "if" if k == 0 else "elif"
        lines.append(f"    {kw} state == {k}:")
        lines.append(f"        return sys_{s}({args})")
    lines.append(f"    return sys_a({args})")
    return "\n".join(lines) + "\n"


#: ``_generated/__init__.py``: importing the kernels installs the compile notice.
PACKAGE_INIT = '''"""Generated code (do not edit); see bigfoot_gym.derivation.

Importing the kernels installs the one-line notice printed when they compile
(`bigfoot_gym._compile_notice`).
"""

from bigfoot_gym import _compile_notice

_compile_notice.install()
'''


def generate(path: Path = GENERATED) -> str:
    """Derive the model and write the kernel module. Returns the text written."""
    printer = _Printer({"fully_qualified_modules": True})
    d = sym.derive()
    specs = kernel_specs(d)
    header = [
        "# DO NOT EDIT: generated by `python -m bigfoot_gym.derivation` from",
        "# bigfoot_gym/derivation/model.py and codegen.py.",
        f"# source-hash: {source_hash()}",
        f"# sympy: {sp.__version__}",
        '"""Numba kernels of the Big Foot model, generated from the sympy derivation."""',
        "",
        "import math",
        "",
        "from numba import njit",
        "",
        f"SOURCE_HASH = {source_hash()!r}",
        f"N_PARAMS = {len(PARAM_NAMES)}",
        "",
    ]
    blocks = [_render(s, printer) for s in specs]
    blocks.append(_dispatcher("stance_map", ("q", "p"), "array"))
    blocks.append(_dispatcher("stance_bias", ("q", "qd", "p"), "array"))
    blocks.append(_dispatcher("contact_offset", ("q", "p"), "array"))
    blocks.append(_dispatcher("height", ("q", "p"), "scalar"))
    blocks.append(_dispatcher("contact_jacobian", ("q", "p"), "array"))
    blocks.append(_dispatcher("contact_jdot", ("q", "qd", "p"), "array"))
    blocks.append(_render_mass_bias(d, printer))
    blocks.append(_render_free_mass_bias(d))
    for state in (*sym.STATE_NAMES, "ds"):
        blocks.append(_render_system(d, state, printer))
    for state in (*sym.STATE_NAMES, "ds"):
        blocks.append(_render_dynamics(d, state, printer))
    blocks.append(_fused_dispatcher())
    text = "\n".join(header) + "\n" + "\n\n".join(blocks)
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.parent / "__init__.py").write_text(PACKAGE_INIT)
    path.write_text(text)
    return text
