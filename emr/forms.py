"""Causal forms of elements, and their choice from what the neighbours impose.

A conversion has no causality of its own (``shared/EMR.md``): the accumulations and
sources around it decide, on each of its links, which side imposes which variable.
An element therefore has one or more *forms*, each an ordinary element view — ports
with a fixed ``imposes``, relations, closed-form inverses — and the graph gives each
element the form its neighbours allow before the variable graph is built.

The forms of an element are

* ``default`` — the ports and relations its class declares;
* ``reversed`` — every port imposes the variable it received, each port relation being
  replaced by its declared closed-form inverse ``inv__<out>__<arg>`` for the variable
  received on the other port (a gearbox driven from its low-speed shaft:
  :math:`\\Omega_{out} = \\Omega_{in}/k`, :math:`T_{in} = T_{out}/(k\\alpha)`); the
  original relations become the inverses of the new ones.  Derived whenever the
  inverses exist;
* ``mirrored`` — declared by ``mirror = True``: the ports swap their sides, each
  keeping its variables and what it imposes (ports named ``in`` and ``out`` keep their
  names and swap what they carry; ports named after what they carry change side) (a chopper's low side faces the inductor
  whether the inductor is upstream or downstream; a machine fed from its shaft is a
  generator).  The relations are kept; since the power of a link counts positive
  downstream, the *through* variable of a port that changed side (current, torque,
  force: ``Domain.through``) changes sign, so each relation is wrapped as
  :math:`y = \\pm f(\\ldots, -x_{through}, \\ldots)`.

`resolve` chooses the forms of a graph: per group of flexible elements linked to each
other, the first assignment (defaults first) under which every link has one imposing
side per variable and matching domains.  A graph valid with every default keeps them.
Where no assignment exists, the defaults stay (forms forced by the domains of the links
excepted) and the check reports the doubly imposed links as it always did.
"""
from __future__ import annotations

import inspect
import types
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from numba.extending import register_jitable

from .cache import LRU, fingerprint
from .errors import SharedElementError
from .ports import EFFORT, FLOW, IN, OUT, Port
from .relations import OUTPUTS, is_multi, outputs_of, producers

DEFAULT = "default"
REVERSED = "reversed"
MIRRORED = "mirrored"
AUDIT = ("loss", "stored", "supplied")
#: Assignments tried per group of flexible elements before the defaults are kept.
MAX_TRIES = 20000
#: Element → (weak reference to the graph whose causal assignment oriented it, its form).
#: Kept beside the elements, weakly on both sides, so that an element stays picklable
#: and is forgotten with its graph.  Not a cache (the state of live elements): bounded
#: by the elements alive.
_OWNERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Form:
    """One causal form of an element: what its ports impose and how it computes it.

    Attributes
    ----------
    name : str
        ``"default"``, ``"reversed"`` or ``"mirrored"``.
    ports : dict of str to Port
        The ports in this form (same names as the class declares; a mirrored form's
        ports named after what they carry change sides).
    relations : dict of str to callable
        Relations, as the element's ``relations``.
    inverses : dict of (str, str) to callable
        Closed-form inverses ``(output, argument) → function(p, output, *others)``.
    tie_gain : callable or None
        Ratio of the tied variables on the ``in`` and ``out`` ports (conflict rules).
    description : str
        One line saying what the form is.
    through : frozenset of str
        Local variables whose sign the form changed (a mirrored form's through variables).
    """

    name: str
    ports: Mapping[str, Port]
    relations: Mapping[str, Callable]
    inverses: Mapping[tuple[str, str], Callable]
    tie_gain: Callable | None = None
    description: str = ""
    through: frozenset = field(default_factory=frozenset)

    def summary(self) -> str:
        """``in imposes i_O, out imposes u_h``."""
        return ", ".join(f"{n} imposes {p.imposed}" for n, p in self.ports.items())


def _args(fn) -> list[str]:
    return list(inspect.signature(fn).parameters)[1:]


def derive_forms(default: Form, mirror: bool) -> dict[str, Form]:
    """Every form of an element, from its default form.

    Parameters
    ----------
    default : Form
        The form the class declares.
    mirror : bool
        Whether the class declares the mirrored form (``mirror = True``).
    """
    out = {DEFAULT: default}
    rev = _reversed(default)
    if rev is not None:
        out[REVERSED] = rev
    if mirror:
        mir = _mirrored(default)
        if mir is not None:
            out[MIRRORED] = mir
    return out


def _reversed(form: Form) -> Form | None:
    ports = form.ports
    if len(ports) not in (1, 2):
        return None
    received_on = {p.received: n for n, p in ports.items()}
    replaced: dict[str, str] = {}       # port relation → the received variable it is inverted for
    for pname, port in ports.items():
        y = port.imposed
        if y not in form.relations:
            return None                 # a state: integral causality is fixed
        args = _args(form.relations[y])
        if len(ports) == 1:
            cands = [a for a in args if a == port.received]
        else:
            cands = [a for a in args if a in received_on and received_on[a] != pname]
        if len(cands) != 1 or (y, cands[0]) not in form.inverses:
            return None
        replaced[y] = cands[0]
    if len(set(replaced.values())) != len(replaced):
        return None
    rels = {k: v for k, v in form.relations.items() if k not in replaced}
    invs = {k: v for k, v in form.inverses.items() if k[0] not in replaced}
    for y, x in replaced.items():
        rels[x] = form.inverses[(y, x)]
        # the relation turned round is the inverse of the new one: (p, x, others)
        invs[(x, y)] = _wrap(form.relations[y], first=x)
    new_ports = {n: Port(p.domain, p.side, FLOW if p.imposes == EFFORT else EFFORT, p.effort, p.flow)
                 for n, p in ports.items()}
    gain = form.tie_gain
    return Form(REVERSED, new_ports, rels, invs, gain,
                "each port imposes what the declared form receives (relations turned round by their inverses)")


def _through(port: Port) -> str:
    return port.flow if port.domain.through == FLOW else port.effort


def _mirrored(form: Form) -> Form | None:
    if set(form.ports) == {"in", "out"}:
        # ports named after their side keep their names: the two swap what they carry
        pa, pb = form.ports["in"], form.ports["out"]
        new_ports = {"in": Port(pb.domain, pa.side, pb.imposes, pb.effort, pb.flow),
                     "out": Port(pa.domain, pb.side, pa.imposes, pa.effort, pa.flow)}
    elif len(form.ports) >= 2:
        # ports named after what they carry (an inverter's dc, d, q) change sides
        new_ports = {n: Port(p.domain, OUT if p.side == IN else IN, p.imposes, p.effort, p.flow)
                     for n, p in form.ports.items()}
    else:
        return None
    through = frozenset(_through(p) for p in form.ports.values())
    # a relation of several outputs negates those of its outputs that are through variables
    rels = {k: _wrap(fn, through=through, negate_out=(tuple(o in through for o in outputs_of(k, fn))
                                                       if is_multi(fn) else k in through))
            for k, fn in form.relations.items()}
    invs = {(y, x): _wrap(fn, through=through, negate_out=x in through) for (y, x), fn in form.inverses.items()}
    gain = None
    if form.tie_gain is not None:
        gain = _inverse_gain(form.tie_gain)
    return Form(MIRRORED, new_ports, rels, invs, gain,
                "ports swapped sides (through variables counted the other way)", through)


#: One inverse tie gain per gain function (a plain Python closure calling it, so that a
#: change of its code reaches it), the least recently used dropped beyond the bound.
_GAIN_CACHE = LRU("emr.forms.gains", 1024)
#: Wrappers of relations (`_wrap`) and the copies of the relations they call, by function
#: and fingerprint, the least recently used dropped beyond the bound.
_WRAP_CACHE = LRU("emr.forms.wrappers", 1024)
_JITABLE = LRU("emr.forms.jitable", 1024)


def _inverse_gain(fn):
    gain = _GAIN_CACHE.get(fn)
    if gain is None:
        def gain(p):
            g = fn(p)
            return 1.0 / g if g else 0.0
        _GAIN_CACHE[fn] = gain
    return gain


def _jitable(fn, print_: str):
    # numba keeps the machine code of a function registered with register_jitable for
    # as long as the process lives, whatever becomes of its __code__: the wrapper calls
    # a copy of the function as it is now, registered once per fingerprint
    key = (fn, print_)
    copy = _JITABLE.get(key)
    if copy is None:
        copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__kwdefaults__ = fn.__kwdefaults__
        copy.__qualname__, copy.__module__, copy.__doc__ = fn.__qualname__, fn.__module__, fn.__doc__
        _JITABLE[key] = copy = register_jitable(copy)
    return copy


def _wrap(fn, *, through=frozenset(), negate_out=False, first=None):
    """``fn`` with its through arguments negated, its output negated, ``first`` moved first.

    ``negate_out`` is one flag, or for a relation of several outputs (`emr.computes`) a
    flag per output.  The wrapper is plain Python calling ``fn`` as it is now (a copy,
    registered with numba so that the compiled loop inlines both), and computes the
    outputs ``fn`` declares.  One wrapper per (function, its fingerprint, change): a
    function whose code was replaced in place gets a new one.
    """
    args = _args(fn)
    neg = [a for a in args if a in through]
    order = list(args)
    if first is not None and first in order:
        order.remove(first)
        order.insert(0, first)
    if isinstance(negate_out, tuple) and not any(negate_out):
        negate_out = False
    if not neg and not negate_out and order == args:
        return fn
    print_ = fingerprint(fn)
    key = (fn, print_, frozenset(neg), negate_out, tuple(order))
    known = _WRAP_CACHE.get(key)
    if known is not None:
        return known
    call = ", ".join(["p"] + [f"-{a}" if a in neg else a for a in args])
    if isinstance(negate_out, tuple):
        parts = ", ".join(f"-_r[{k}]" if flag else f"_r[{k}]" for k, flag in enumerate(negate_out))
        body = f"_r = _f({call})\n    return ({parts},)"
    else:
        body = "return " + (f"-_f({call})" if negate_out else f"_f({call})")
    name = getattr(fn, "__name__", "relation")
    src = f"def {name}({', '.join(['p'] + order)}):\n    {body}\n"
    ns: dict = {"_f": _jitable(fn, print_)}
    exec(compile(src, f"<emr form of {name}>", "exec"), ns)
    wrapped = ns[name]
    wrapped.__doc__ = fn.__doc__
    if is_multi(fn):
        setattr(wrapped, OUTPUTS, getattr(fn, OUTPUTS))
    _WRAP_CACHE[key] = wrapped
    return wrapped


def class_inverses(cls) -> dict[tuple[str, str], Callable]:
    """Closed-form inverses a class declares: ``{(output, argument): function}``."""
    out = {}
    for klass in reversed(cls.__mro__):
        for attr, value in vars(klass).items():
            if attr.startswith("inv__") and isinstance(value, staticmethod):
                parts = attr.split("__")
                key = (parts[1], parts[2]) if len(parts) == 3 else (attr, "")
                out[key] = value.__func__
    return out


def inverse_problems(relations, inverses) -> list[str]:
    """What is wrong with declared inverses: a name matching no relation and argument, a bad signature.

    A misspelled inverse would otherwise be ignored and a numeric solver used instead.
    """
    out = []
    for (output, arg), fn in inverses.items():
        name = f"inv__{output}__{arg}" if arg else output
        if not arg:
            out.append(f"inverse '{name}' must be named inv__<output>__<argument>")
            continue
        # the output of a relation of one, or one of the outputs of a relation of several
        produced = producers(relations)[0]
        owner = produced.get(output, (None,))[0]
        if owner is None or output.startswith(("d_", "next_")) or output in AUDIT:
            known = ", ".join(k for k in produced if not k.startswith(("d_", "next_")) and k not in AUDIT)
            out.append(f"inverse '{name}' inverts no relation '{output}' (relations: {known or 'none'})")
            continue
        rel = owner
        rel_args = _args(relations[rel])
        if arg not in rel_args:
            what = f"relation '{output}'" if rel == output else f"relation '{rel}' (computing '{output}')"
            out.append(f"inverse '{name}': {what} has no argument '{arg}' "
                       f"(arguments: {', '.join(rel_args) or 'none'})")
            continue
        try:
            names = [prm for prm in inspect.signature(fn).parameters]
        except (TypeError, ValueError):
            out.append(f"inverse '{name}' has no inspectable signature")
            continue
        if names[:2] != ["p", output]:
            out.append(f"inverse '{name}' must take (p, {output}, ...), takes ({', '.join(names)})")
            continue
        others = set(rel_args) - {arg}
        stray = [n for n in names[2:] if n not in others]
        if stray:
            out.append(f"inverse '{name}' reads {', '.join(map(repr, stray))}, which "
                       f"{'is no other argument' if len(stray) == 1 else 'are no other arguments'} "
                       f"of relation '{rel}'")
    return out


# --- choosing the forms of a graph --------------------------------------------------------------
def _fits(pa: Port, pb: Port, causal: bool = True) -> bool:
    if pa.domain != pb.domain or pa.side == pb.side:
        return False
    return not causal or pa.imposes != pb.imposes


def resolve(graph) -> dict[str, str]:
    """Give every element of ``graph`` with several forms the one its neighbours allow.

    Returns
    -------
    dict of str to str
        ``{element: form}`` for every element that has more than one form.
    """
    forms = {name: el.causal_forms() for name, el in graph.elements.items()}
    flexible = [name for name, f in forms.items() if len(f) > 1]
    if not flexible:
        return {}
    flex = set(flexible)
    edges: dict[str, list] = {name: [] for name in flexible}
    for ln in graph.links:
        ua, ub = ln.up.element.name, ln.down.element.name
        if ua not in graph.elements or ub not in graph.elements:
            continue
        for me, mp, other, op in ((ua, ln.up.name, ub, ln.down.name), (ub, ln.down.name, ua, ln.up.name)):
            if me in flex:
                edges[me].append((mp, other, op))
    chosen: dict[str, str] = {}
    valid: dict[str, str] = {}
    for group in _groups(flexible, edges):
        pick = _search(graph, group, forms, edges, causal=True)
        if pick is not None:
            valid.update(pick)
        else:
            pick = _search(graph, group, forms, edges, causal=False) or {n: DEFAULT for n in group}
        chosen.update(pick)
    for name, fname in valid.items():
        refuse_shared(graph, graph.elements[name], fname)
    for name, fname in chosen.items():
        graph.elements[name].orient(fname)
    for name, fname in valid.items():
        _OWNERS[graph.elements[name]] = (weakref.ref(graph), fname)
    return chosen


def refuse_shared(graph, el, form: str) -> None:
    """Refuse to put ``el`` in ``form`` when another graph holding it chose another form.

    The form lives on the element (its ports and relations are the form's): an element
    object in two graphs needing two forms would silently follow the graph checked
    last.  The graph whose causal assignment last oriented the element is remembered
    (weakly); while it still holds the element, a second graph needing another form
    is refused.  Copies of a graph (`Graph.copy` shares elements) need the same forms
    and pass.

    Raises
    ------
    SharedElementError
        Naming the element, both graphs and both forms.
    """
    owner = _OWNERS.get(el)
    other = owner[0]() if owner is not None else None
    if other is None or other is graph or other.elements.get(el.name) is not el or owner[1] == form:
        return
    raise SharedElementError(el.name, (other.name, graph.name), (owner[1], form))


def _groups(flexible, edges):
    seen: set = set()
    flex = set(flexible)
    for start in flexible:
        if start in seen:
            continue
        group, todo = [], [start]
        seen.add(start)
        while todo:
            n = todo.pop(0)
            group.append(n)
            for _, other, _ in edges[n]:
                if other in flex and other not in seen:
                    seen.add(other)
                    todo.append(other)
        yield group


def _search(graph, group, forms, edges, causal):
    """First assignment of forms (defaults first, elements in breadth-first order)."""
    members = set(group)

    def allowed(name, fname, assign):
        spec = forms[name][fname].ports
        for mp, other, op in edges[name]:
            if mp not in spec:
                return False
            if other in members:
                if other not in assign:
                    continue
                ospec = forms[other][assign[other]].ports[op]
            else:
                ospec = graph.elements[other].ports[op]
            if not _fits(spec[mp], ospec, causal):
                return False
        return True

    order = sorted(group, key=lambda n: (sum(o in members for _, o, _ in edges[n]), group.index(n)))
    assign: dict[str, str] = {}
    tries = [0]

    def step(k):
        if k == len(order):
            return True
        name = order[k]
        for fname in forms[name]:
            tries[0] += 1
            if tries[0] > MAX_TRIES:
                return False
            if allowed(name, fname, assign):
                assign[name] = fname
                if step(k + 1):
                    return True
                del assign[name]
        return False

    return dict(assign) if step(0) else None


def fit_link(graph, a, b) -> None:
    """Before two ports are linked: orient an element whose link needs another form.

    A machine's ``in`` port is electrical in its declared form; linked to a shaft, the
    machine takes the form whose ``in`` port is the mechanical one (a generator).  An
    element whose ports are named after what they carry (an inverter's ``dc``, ``d``,
    ``q``) takes the form whose port sides fit the link.  The forms of the element's
    links already made must still fit.  Does nothing where the link fits already or no
    form makes it fit.
    """
    if a.spec.domain == b.spec.domain and a.spec.side != b.spec.side:
        return
    for ref, other in ((b, a), (a, b)):
        el = ref.element
        linked = [(n, graph.link_of(el.port(n))) for n in el.ports if n != ref.name]
        for fname, form in el.causal_forms().items():
            port = form.ports.get(ref.name)
            if port is None or port.domain != other.spec.domain or port.side == other.spec.side:
                continue
            if all(ln is None or (form.ports[n].domain, form.ports[n].side) == (el.ports[n].domain, el.ports[n].side)
                   for n, ln in linked):
                refuse_shared(graph, el, fname)
                el.orient(fname)
                return


def describe(graph) -> list[str]:
    """One line per element not in its declared form: ``'chop': mirrored (in imposes …)``."""
    lines = []
    for name, fname in resolve(graph).items():
        if fname != DEFAULT:
            form = graph.elements[name].causal_forms()[fname]
            lines.append(f"'{name}' ({type(graph.elements[name]).__name__}): {fname} form — {form.summary()}")
    return lines


__all__ = [
    "DEFAULT",
    "MAX_TRIES",
    "MIRRORED",
    "REVERSED",
    "Form",
    "class_inverses",
    "derive_forms",
    "describe",
    "fit_link",
    "inverse_problems",
    "refuse_shared",
    "resolve",
]
