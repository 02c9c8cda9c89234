"""Parallel couplings: one variable shared by every branch, the other summed (eq. 24)."""
from __future__ import annotations

from pydantic import Field

from ..cache import LRU
from ..domains import DOMAINS, ELECTRICAL, ROTATION, TRANSLATION
from ..elements import MonoCoupling
from ..generated import define_functions
from ..params import Params
from ..ports import EFFORT, FLOW, IN, OUT, Port


def summed(p, parts):
    """The relation of a node's summed variable: :math:`y = \\sum_k y_k` (``parts`` a group)."""
    total = 0.0
    for x in parts:
        total += x
    return total


class _SharedNode(MonoCoupling, abstract=True):
    """What the parallel node and the split node share: one variable shared by every
    branch, the other summed, in one domain (a subclass sets ``shared_kind`` and ``domain``)."""

    dynamic_ports = True
    relation_names = ()
    #: which variable of the pair is shared by the branches
    shared_kind = EFFORT
    domain = ELECTRICAL

    @staticmethod
    def tie_gain(p):
        return 1.0

    def _names(self):
        d = self.domain
        return (d.effort.symbol, d.flow.symbol) if self.shared_kind == EFFORT else (d.flow.symbol, d.effort.symbol)


class ParallelCoupling(_SharedNode):
    """Parallel node of ``n_inputs`` upstream branches and one downstream link.

    .. math:: s_k = s \\;(k = 1..n), \\qquad y = \\sum_{k=1}^{n} y_k

    The downstream side imposes the shared variable ``s`` (a bus voltage, a vehicle
    speed); each branch imposes its part ``y_k`` (a converter current, a wheel force).
    The node is lossless: :math:`s\\,y = \\sum_k s_k y_k`.
    """

    class Params(Params):
        n_inputs: int = Field(2, ge=2, le=64, description="number of upstream branches [-]")

    def make_ports(self):
        s, y = self._names()
        n = self.params.n_inputs
        imposes_branch = self.shared_kind
        imposes_out = FLOW if self.shared_kind == EFFORT else EFFORT
        ports = {}
        for k in range(1, n + 1):
            names = {"effort": f"{s}{k}", "flow": f"{y}{k}"} if self.shared_kind == EFFORT else \
                {"effort": f"{y}{k}", "flow": f"{s}{k}"}
            ports[f"in{k}"] = Port(self.domain, IN, imposes_branch, **names)
        names = {"effort": s, "flow": y} if self.shared_kind == EFFORT else {"effort": y, "flow": s}
        ports["out"] = Port(self.domain, OUT, imposes_out, **names)
        return ports

    def make_groups(self):
        s, y = self._names()
        return {"parts": tuple(f"{y}{k}" for k in range(1, self.params.n_inputs + 1))}

    def make_relations(self):
        s, y = self._names()
        rels = {f"{s}{k}": shared_relation(s) for k in range(1, self.params.n_inputs + 1)}
        rels[y] = summed
        return rels


class SplitCoupling(_SharedNode):
    """Parallel node of one upstream link and ``n_outputs`` downstream branches.

    .. math:: s_k = s \\;(k = 1..n), \\qquad y = \\sum_{k=1}^{n} y_k

    The upstream side imposes the shared variable ``s`` (a battery's voltage, a shaft's
    speed) and receives the sum; each branch receives ``s`` and imposes its part.
    Lossless: :math:`s\\,y = \\sum_k s_k y_k`.
    """

    class Params(Params):
        n_outputs: int = Field(2, ge=2, le=64, description="number of downstream branches [-]")

    def make_ports(self):
        s, y = self._names()
        shared_imposed = self.shared_kind
        summed_imposed = FLOW if self.shared_kind == EFFORT else EFFORT
        ports = {}
        names = {"effort": s, "flow": y} if self.shared_kind == EFFORT else {"effort": y, "flow": s}
        ports["in"] = Port(self.domain, IN, summed_imposed, **names)
        for k in range(1, self.params.n_outputs + 1):
            names = {"effort": f"{s}{k}", "flow": f"{y}{k}"} if self.shared_kind == EFFORT else \
                {"effort": f"{y}{k}", "flow": f"{s}{k}"}
            ports[f"out{k}"] = Port(self.domain, OUT, shared_imposed, **names)
        return ports

    def make_groups(self):
        _, y = self._names()
        return {"parts": tuple(f"{y}{k}" for k in range(1, self.params.n_outputs + 1))}

    def make_relations(self):
        s, y = self._names()
        rels = {f"{s}{k}": shared_relation(s) for k in range(1, self.params.n_outputs + 1)}
        rels[y] = summed
        return rels


class DCSplit(SplitCoupling):
    """A DC source shared by several converters: one voltage, the currents drawn add up.

    .. math:: u_k = u, \\qquad i = \\sum_k i_k
    """

    shared_kind = EFFORT
    domain = ELECTRICAL


class ShaftCoupling(ParallelCoupling):
    """Several torques on one shaft (a machine on a planetary ring): one speed, torques added.

    .. math:: \\Omega_k = \\Omega, \\qquad T = \\sum_k T_k
    """

    shared_kind = FLOW
    domain = ROTATION

    def _names(self):
        return "omega", "T"


#: One relation per argument name (the names of a process's graphs), the least recently
#: used dropped beyond the bound: made again, it has the same fingerprint, so compiled
#: loops that use it are still reused.
_SHARED_CACHE = LRU("emr.library.couplings.shared", 1024)


def shared_relation(arg: str):
    """The relation :math:`s_k = s` of a node's branch, its argument named ``arg``.

    The argument must carry the shared variable's local name (relations read their
    inputs by name); one function per name, shared by every node.
    """
    fn = _SHARED_CACHE.get(arg)
    if fn is None:
        # registered with linecache (define_functions): its source is readable, for
        # tracebacks and for the C translator (emr.codegen.ctranslate)
        src = f"def shared(p, {arg}):\n    return {arg}\n"
        fn = _SHARED_CACHE[arg] = define_functions(src, ["shared"], {}, f"emr shared {arg}")["shared"]
    return fn


class DCBus(ParallelCoupling):
    """DC bus, eq. (24): the bus voltage is shared, the branch currents add up.

    .. math:: u_k = u_{bus}, \\qquad i_{bus} = \\sum_k i_{O,k}
    """

    shared_kind = EFFORT
    domain = ELECTRICAL


class WheelCoupling(ParallelCoupling):
    """Mechanical coupling of several wheels on one chassis: one speed, forces added.

    .. math:: v_k = v, \\qquad F = \\sum_k F_k
    """

    shared_kind = FLOW
    domain = TRANSLATION


__all__ = ["ParallelCoupling", "DCBus", "WheelCoupling", "SplitCoupling", "DCSplit", "ShaftCoupling", "DOMAINS"]
