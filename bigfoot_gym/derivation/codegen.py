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
    return specs


class _Printer(PythonCodePrinter):
    """Plain ``math`` calls, which numba compiles; integer powers as products."""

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
# Fused right-hand sides: one straight-line function per contact state that evaluates
# M, h, B and Ḃu, forms Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃu) and solves it with an unrolled
# Cholesky factorisation, all in local scalars (no array traffic in the hot loop).
# ---------------------------------------------------------------------------------------------
def _fused_parts(d: sym.Derivation, state: str):
    """(B with symbolic V entries, V entries, Ḃu (7), independent speeds, qd (7)) of a state."""
    if state == "ds":
        u = [sym.dth1, sym.dth2]
        Bmat = d.ds_map
        vnames = {}
        bu = list(d.ds_bias)
    else:
        u = list(sym.U4)
        V = d.stance_map[state]
        vnames = {}
        Bmat = sp.zeros(7, 4)
        for a in range(4):
            Bmat[a, a] = 1
        for k in range(3):
            for a in range(4):
                if V[k, a] != 0:
                    name = sp.Symbol(f"V_{k}_{a}")
                    vnames[name] = V[k, a]
                    Bmat[4 + k, a] = name
        bu = [0, 0, 0, 0] + list(d.stance_bias[state])
    qd = [sum((Bmat[i, a] * u[a] for a in range(len(u))), sp.S.Zero) for i in range(7)]
    return Bmat, vnames, bu, u, qd


def _render_fused(d: sym.Derivation, state: str, printer: _Printer) -> str:
    Bmat, vnames, bu, u, qd = _fused_parts(d, state)
    n = len(u)
    vsub = dict(vnames)
    qd_true = [e.subs(vsub) for e in qd]
    subs_qd = dict(zip(list(sym.QD), qd_true, strict=True))
    if state == "ds":
        subs_qd[sym.dphi] = 0
    M = d.mass_matrix
    h = d.bias.subs(subs_qd)
    bu = [sp.sympify(e).subs(subs_qd) for e in bu]
    if state == "ds":
        M = M.subs(sym.phi, 0)
        h = h.subs(sym.phi, 0)
        bu = [e.subs(sym.phi, 0) for e in bu]
    named = []
    for name, e in vnames.items():
        named.append((name.name, e))
    for i in range(7):
        for j in range(i, 7):
            if M[i, j] != 0:
                named.append((f"M_{i}_{j}", M[i, j]))
    for i in range(7):
        if h[i] != 0:
            named.append((f"h_{i}", h[i]))
    for i in range(7):
        if bu[i] != 0:
            named.append((f"bu_{i}", bu[i]))
    exprs = [e.subs(sp.sqrt(sym.H_B**2 - sym.L**2), _H) for _, e in named]
    reps, reduced = sp.cse(exprs, optimizations="basic", symbols=sp.numbered_symbols("x"))
    used = set()
    for e in [r for _, r in reps] + list(reduced):
        used |= {s.name for s in e.free_symbols}
    args = (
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
    body = []
    if "H" in used:
        used |= {"H_B", "L"}
    body += [f"{nm} = p[{i}]" for i, nm in enumerate(PARAM_NAMES) if nm in used]
    if "H" in used:
        body.append("H = math.sqrt(H_B*H_B - L*L)")
    if state == "ds":
        body.append("phi = 0.0")
    body += [f"{s} = {printer.doprint(r)}" for s, r in reps]
    body += [f"{nm} = {printer.doprint(r)}" for (nm, _), r in zip(named, reduced, strict=True)]
    have = {nm for nm, _ in named}

    def Mij(i, j):
        a, b = (i, j) if i <= j else (j, i)
        return f"M_{a}_{b}" if f"M_{a}_{b}" in have else None

    def term(*factors):
        return "*".join(factors)

    def Bentry(i, a):
        e = Bmat[i, a]
        if e == 0:
            return None
        if e == 1:
            return "1"
        return printer.doprint(e.subs(sp.sqrt(sym.H_B**2 - sym.L**2), _H))

    def qd_lines():
        # Ẋ, Ẏ, Ż = rows 4..6 of B times u
        lines = []
        for i in (4, 5, 6):
            parts = [f"({Bentry(i, a)})*{u[a].name}" for a in range(n) if Bentry(i, a)]
            lines.append(f"qd_{i} = {' + '.join(parts) if parts else '0.0'}")
        return lines

    Q = ["Q0", "Q1", "Q2", "Q3", None, None, None]
    # r = Q - h - M bu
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
    # fr = Bᵀ r ; MB = M B ; Mr = Bᵀ M B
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
    # the linear system without its solution, for the stick-slip friction of the core
    sys_text = ""
    if state != "ds":
        sb = list(body) + qd_lines()
        items = [f"A_{a}_{c}" for a in range(n) for c in range(a, n)]
        items += [f"f_{a}" for a in range(n)]
        for i in (4, 5, 6):
            items.append(f"bu_{i}" if f"bu_{i}" in have else "0.0")
            items += [Bentry(i, a) or "0.0" for a in range(n)]
        items += ["qd_4", "qd_5", "qd_6"]
        sb.append("return (" + ", ".join(items) + ",)")
        sdoc = (
            f'    """Generated: the reduced system A u̇ = f in state {state}, unsolved. Returns '
            "(A upper triangle row by row (10), f (4), for Ẍ, Ÿ, Z̈: Ḃu and the row of B "
            '(5 each), Ẋ, Ẏ, Ż)."""'
        )
        sys_text = (
            "\n".join(
                ["@njit(cache=True)", f"def sys_{state}({', '.join(args)}):", sdoc]
                + ["    " + ln for ln in sb]
            )
            + "\n\n\n"
        )
    # unrolled Cholesky A = L Lᵀ and the two triangular solves
    for j in range(n):
        s = f"A_{j}_{j}" + "".join(f" - L_{j}_{k}*L_{j}_{k}" for k in range(j))
        body.append(f"s = {s}")
        body.append("if not s > 0.0:")
        body.append("    return (0.0,) * 12")
        body.append(f"L_{j}_{j} = math.sqrt(s)")
        for i in range(j + 1, n):
            s = f"A_{j}_{i}" + "".join(f" - L_{i}_{k}*L_{j}_{k}" for k in range(j))
            body.append(f"L_{i}_{j} = ({s})/L_{j}_{j}")
    for i in range(n):
        s = f"f_{i}" + "".join(f" - L_{i}_{k}*z_{k}" for k in range(i))
        body.append(f"z_{i} = ({s})/L_{i}_{i}")
    for i in range(n - 1, -1, -1):
        s = f"z_{i}" + "".join(f" - L_{k}_{i}*ud_{k}" for k in range(i + 1, n))
        body.append(f"ud_{i} = ({s})/L_{i}_{i}")
    # q̈ = B u̇ + Ḃu, q̇ of the positions
    outs = []
    for i in range(7):
        parts = [f"bu_{i}"] if f"bu_{i}" in have else []
        for a in range(n):
            be = Bentry(i, a)
            if be is None:
                continue
            parts.append(f"ud_{a}" if be == "1" else f"({be})*ud_{a}")
        body.append(f"qdd_{i} = {' + '.join(parts) if parts else '0.0'}")
    body += qd_lines()
    outs = ["1.0"] + [f"qdd_{i}" for i in range(4)] + ["qd_4", "qd_5", "qd_6"]
    outs += ["qdd_4", "qdd_5", "qdd_6"]
    if state == "ds":
        body.append(
            "qd_3 = "
            + " + ".join(
                f"({Bentry(3, a)})*{u[a].name}" for a in range(n) if Bentry(3, a) is not None
            )
        )
        outs.append("qd_3")
    else:
        outs.append("dpsi")
    body.append("return " + ", ".join(outs))
    doc = (
        f'    """Generated: reduced dynamics in state {state}. Returns (ok, θ̈1, θ̈2, φ̈, ψ̈, '
        'Ẋ, Ẏ, Ż, Ẍ, Ÿ, Z̈, ψ̇)."""'
    )
    lines = ["@njit(cache=True)", f"def dyn_{state}({', '.join(args)}):", doc]
    lines += ["    " + ln for ln in body]
    return sys_text + "\n".join(lines) + "\n"


def _fused_dispatcher() -> str:
    args = "th1, th2, phi, psi, dth1, dth2, dphi, dpsi, p, beta, Q0, Q1, Q2, Q3"
    lines = ["@njit(cache=True)", f"def dyn(state, {args}):"]
    lines.append('    """Generated: reduced dynamics for contact state 0..4 (a, b, c, d, ds)."""')
    for k, s in enumerate((*sym.STATE_NAMES, "ds")):
        kw = "if" if k == 0 else "elif"
        lines.append(f"    {kw} state == {k}:")
        lines.append(f"        return dyn_{s}({args})")
    lines.append(f"    return dyn_a({args})")
    lines += ["", "", "@njit(cache=True)", f"def sys(state, {args}):"]
    lines.append('    """Generated: the unsolved reduced system for contact state 0..3."""')
    for k, s in enumerate(sym.STATE_NAMES):
        kw = "if" if k == 0 else "elif"
        lines.append(f"    {kw} state == {k}:")
        lines.append(f"        return sys_{s}({args})")
    lines.append(f"    return sys_a({args})")
    return "\n".join(lines) + "\n"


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
    for state in (*sym.STATE_NAMES, "ds"):
        blocks.append(_render_fused(d, state, printer))
    blocks.append(_fused_dispatcher())
    text = "\n".join(header) + "\n" + "\n\n".join(blocks)
    path.parent.mkdir(parents=True, exist_ok=True)
    init = path.parent / "__init__.py"
    if not init.exists():
        init.write_text('"""Generated code (do not edit); see bigfoot_gym.derivation."""\n')
    path.write_text(text)
    return text
