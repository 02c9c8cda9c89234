"""The inversion rules of EMR, one per kind of element met on a tuning path.

`InversionRules` is the half of the derivation that builds blocks; `inversion.derive`
walks the paths and calls it for each relation met (``shared/EMR.md``, "Inversion"):

* an accumulation gets a closed-loop controller (`_controller`): the relation solved
  for the path variable, the disturbances compensated, the gains tuned from the
  element's own parameters unless given;
* a conversion gets a direct inversion (`_direct`): the element's declared inverse,
  else an exact secant step on an affine relation, else a warm-started Newton
  iteration (`_solver`), with a `NumericInversionWarning`;
* a tuning input read by an inversion gets an estimator (`_estimate`) at the
  equilibrium of its first accumulation;
* a coupling gets a distribution (`_distribution`, criteria from the strategy) or,
  where references meet on one variable, a weighting (`_weighting`).

How each block reads its measurements (measured, held one step, or nominal) is
`_sensor`/`_wire`.  The methods use the state of `inversion.derive._Deriver` (the
variable graph, the references found so far, the loop settling times).
"""
from __future__ import annotations

import math
import warnings

from emr import Var
from emr.elements import CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI, SOURCE

from .assembly import BlockSpec
from .blocks import jit
from .control import CONTROLLER, DIRECT, DISTRIBUTION, ESTIMATOR, WEIGHTING, Block
from .controllers import PI
from .errors import CriterionError, InversionError, LoopSeparationWarning, NumericInversionWarning
from .numeric import is_affine, scipy_check
from .strategy import RATIO, REFERENCE, WEIGHT

#: Settling time of an objective loop when neither the call nor the graph's meta gives one [s].
DEFAULT_RESPONSE = 1.0
#: Newton iterations of a numeric inversion per evaluation.
NEWTON_ITERS = 30
#: A reference rate nobody gives is differentiated through a first-order filter this many times
#: faster than the loop's settling time.
FILTER_RATIO = 80.0
INF = math.inf


class InversionRules:
    """Block builders of the derivation (mixed into `inversion.derive._Deriver`)."""

    # --- sensors -------------------------------------------------------------------------------------
    def _sensor(self, q, owner, compensation):
        """How a block reads variable ``q``: ('meas'|'hold'|'nominal', nominal value)."""
        rule = self.measure_rule.get(q, True) if self.measure_rule else True
        if isinstance(rule, bool):
            measured, nominal = rule, 0.0
        else:
            try:
                measured, nominal = False, float(rule)
            except (TypeError, ValueError):
                raise InversionError(f"measured['{q}'] must be True, False or a nominal value, got {rule!r}") from None
        if compensation:
            comp = self.comp_rule.get(q, self.comp_all)
            if not comp:
                return "nominal", nominal
        if not measured:
            return "nominal", nominal
        return ("hold" if q in self.held_set else "meas"), None

    def _wire(self, spec, local, q, owner, compensation=True, required=False):
        """Declare how ``spec`` reads ``q`` under name ``local``; returns the expression to use."""
        if q in self.tunings and self.measure_rule.get(q) is not True:
            est = self._estimate(q)
            if est is not None:
                info = self.vg.vars[q]
                spec.inputs[local] = Var(info.unit, f"estimate of '{q}'")
                spec.feeds[local] = est
                spec.estimated.append(q)
                return local
        mode, nominal = self._sensor(q, owner, compensation)
        info = self.vg.vars.get(q)
        unit = info.unit if info else "-"
        if mode == "nominal":
            if required and not _is_number(self.measure_rule.get(q)):
                raise InversionError(f"{owner} needs '{q}' measured: it is no compensation that can be dropped "
                                     f"(or give its nominal value: measured={{'{q}': value}})")
            pname = f"nom_{local}"
            spec.params[pname] = (nominal, f"nominal value of '{q}' (not measured or not compensated) [{unit}]")
            spec.dropped.append(q)
            return f"p.{pname}"
        spec.measured.append(q)
        if mode == "hold":
            raw = f"raw_{local}"
            spec.inputs[raw] = Var(unit, f"measurement of '{q}'")
            spec.feeds[raw] = q
            spec.discrete[local] = Var(unit, f"'{q}' held one step (it depends on a tuning input)")
            spec.add_shared(f"next_{local}", raw)
            spec.held.append(q)
            return local
        spec.inputs[local] = Var(unit, f"measurement of '{q}'")
        spec.feeds[local] = q
        return local

    def _lim(self, q, extra=None):
        lo, hi = self.limits.get(q, (-INF, INF))
        if extra is not None:
            lo, hi = max(lo, extra[0]), min(hi, extra[1])
            if not lo < hi:
                raise InversionError(f"limits on '{q}' from the controller and from limits= do not overlap")
        return lo, hi

    # --- controllers -----------------------------------------------------------------------------------
    def _controller(self, x, a, el):
        vg = self.vg
        info = vg.vars[x]
        rel = f"d_{info.local}"
        fn = el.relations[rel]
        args = _rel_args(el, rel, vg)
        ctl = self.ctl_for.get(x, PI())
        c = float(getattr(el.params, el.coefficient)) if el.coefficient else 1.0
        if not c > 0:
            raise InversionError(f"accumulation '{el.name}': storage coefficient {el.coefficient} = {c} must be > 0")
        outer = self.loop_time.get(x)
        given = self._response_for(el.name, outer is None)
        target = None
        if not ctl.tuned:
            if given is not None:
                target = given
            elif outer is not None:
                target = outer[0] / self.separation
            else:
                target = DEFAULT_RESPONSE
            ctl = ctl.tune(c, target)
            ctl.validate(el.name)
        ts = ctl.settling_time(c)
        sep = None
        if outer is not None:
            sep = outer[0] / ts if ts > 0 else INF
            if sep < 0.95 * self.separation:
                _warn(f"loop of '{el.name}' ({ctl.describe()}, settling {ts:.3g} s) is only ×{sep:.3g} faster "
                      f"than the loop around it ('{outer[1]}', {outer[0]:.3g} s); the separation aimed at is "
                      f"×{self.separation:g}", LoopSeparationWarning)
        name = self._unique(f"ctl_{el.name}")
        spec = BlockSpec(name)
        owner = f"controller '{name}' of '{el.name}'"
        spec.inputs["ref"] = Var(info.unit, f"reference of '{x}'")
        spec.feeds["ref"] = self.ref_of[x]
        spec.inputs["meas"] = Var(info.unit, f"measurement of '{x}'")
        if self._sensor(x, owner, False)[0] == "nominal":
            raise InversionError(f"{owner} needs its state '{x}' measured (no estimator is derived); "
                                 "keep it in measured=")
        spec.feeds["meas"] = x
        spec.measured.append(x)
        exprs = {}
        la = None
        for local, q in args:
            if q == a and la is None:
                la = local
                exprs[local] = "a"
            elif q == x:
                exprs[local] = "meas"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w_{local}", q, owner, compensation=True)
        rate_src = self.obj_rate.get(x) if x in self.objectives else None
        states = dict(ctl.initial_states(c, _initial(self.g, x)))
        rate_expr = "0.0"
        rate_how = None
        if ctl.uses_rate:
            if rate_src is not None and self.rate_how.get(x) is not None:
                spec.inputs["rate"] = Var(f"{info.unit}/s", f"rate of the reference of '{x}'")
                spec.feeds["rate"] = rate_src
                rate_expr = "rate"
                rate_how = self.rate_how[x]
            else:
                # an inner reference, or an objective's reference given at run time, has no known rate:
                # a filtered differentiator whose time constant is 80 times shorter than the loop's
                # settling time, started on the state (the loop at rest)
                states["rf"] = _initial(self.g, x)
                spec.params["tfr"] = (ts / FILTER_RATIO, "time constant of the reference-rate filter [s]")
                rate_expr = "(ref - rf) / p.tfr"
                if rate_src is not None:
                    # the objective's rate input is a feedforward the filter corrects:
                    # drf/dt = rate_in + (ref - rf)/tau; exact when rate_in is, a plain filter when it is 0
                    spec.inputs["rate_in"] = Var(f"{info.unit}/s", f"rate of the reference of '{x}' (0: not fed)")
                    spec.feeds["rate_in"] = rate_src
                    rate_expr = "rate_in + (ref - rf) / p.tfr"
                rate_how = ("" if rate_src is None else f"{rate_src} (0 unless fed) corrected by a ") + (
                            f"filtered differentiator of the reference, (ref - rf)/tau, tau = {ts / FILTER_RATIO:.3g} s "
                            f"(settling time / {FILTER_RATIO:g})")
        params = ctl.params(c)
        lo, hi = self._lim(a, ctl.limits)
        params["lo"] = (lo, "lower limit of the output [unit of the output]")
        params["hi"] = (hi, "upper limit of the output")
        spec.params.update(params)
        for s, v0 in states.items():
            spec.states[s] = Var("-", f"state '{s}' of the {ctl.law} law", float(v0))
        out_local = f"{_var_local(a)}_ref"
        method, solve = self._solver(el, rel, fn, args, la, exprs, "target", owner, spec, a, out_local)
        # the law, the inverse and the anti-windup as variables of the block, each computed
        # once in the loop's causal order (one function computing all of them, called by
        # the output and again by each derivative, cost the FCHEV's six loops 20 ns a step)
        base = spec.arg_list()
        head = ["e = ref - meas", f"rate = {rate_expr}"]
        raw = f"{_var_local(a)}_raw"
        unit_a = vg.vars[a].unit if a in vg.vars else "-"
        spec.internals["q"] = Var("-", f"output of the {ctl.law} law: c times the rate wanted of '{x}'")
        spec.internals[raw] = Var(unit_a, f"inverse of {el.name}.{rel} for '{a}', before the limits")
        spec.internals[out_local] = Var(unit_a, f"reference of '{a}'")
        spec.internals["q_sat"] = Var("-", "law output the limited reference achieves (anti-windup)")
        spec.add("q", base, "\n    ".join(head + ctl.q_source() + ["return q"]))
        spec.add(raw, base + ["q"], "\n    ".join(["target = q / p.c"] + solve + ["return a"]))
        spec.add(out_local, [raw], f"return _clip({raw}, p.lo, p.hi)")
        spec.add("q_sat", base + ["q", raw, out_local], "\n    ".join([
            f"if {out_local} != {raw}:",
            f"    return p.c * _f(PP, {_call_expr(args, {**exprs, la: out_local})})",
            "return q"]))
        derivs = dict(ctl.deriv_source())
        if "rf" in states:
            derivs["rf"] = "rate"
        spec.env.update({"_f": jit(fn), "PP": el.params.as_tuple()})
        for s, expr in derivs.items():
            spec.add(f"d_{s}", base + ["q", "q_sat"], "\n    ".join(head + ["return " + expr]))
        law_doc = f"{ctl.law} controller inverting {el.name}.{rel} for '{a}' (state '{x}')"
        blk = spec.build("inversion-controller", el.name, law_doc)
        gains = {k: v for k, (v, _) in params.items() if k not in ("lo", "hi")}
        b = Block(name, CONTROLLER, el.name, rel, [a], self.ref_of[x], list(spec.measured), list(spec.held),
                  list(spec.dropped), ctl.law, gains, ts, target, outer[1] if outer else None, sep, method, blk)
        b.rate = rate_how
        self._register(b, spec, {a: f"{name}.{out_local}"}, x)
        self._enclose(a, (ts, name))

    def _response_for(self, element, is_objective):
        rt = self.response_in
        if rt is None:
            return None
        if isinstance(rt, dict):
            v = rt.get(element)
        else:
            v = rt if is_objective else None
        if v is None:
            return None
        if not isinstance(v, (int, float)) or not v > 0:
            raise InversionError(f"response_time of '{element}' must be > 0 s, got {v!r}")
        return float(v)

    # --- direct inversions -----------------------------------------------------------------------------
    def _direct(self, y, a, el):
        vg = self.vg
        info = vg.vars[y]
        rel = info.relation
        fn = el.relations[rel]
        args = _rel_args(el, rel, vg)
        name = self._unique(f"inv_{el.name}_{info.local}")
        spec = BlockSpec(name)
        owner = f"inversion '{name}' of '{el.name}.{rel}'"
        if el.kind not in (CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI, SOURCE):
            raise InversionError(f"{owner}: element '{el.name}' of kind '{el.kind}' cannot be inverted")
        spec.inputs["y_ref"] = Var(info.unit, f"reference of '{y}'")
        spec.feeds["y_ref"] = self.ref_of[y]
        exprs, la = {}, None
        for local, q in args:
            if q == a and la is None:
                la = local
                exprs[local] = "a"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w_{local}", q, owner, compensation=False, required=True)
        lo, hi = self._lim(a)
        spec.params["lo"] = (lo, "lower limit of the output")
        spec.params["hi"] = (hi, "upper limit of the output")
        inv = el.inverse(rel, la)
        out_local = f"{_var_local(a)}_ref"
        spec.internals[out_local] = Var(vg.vars[a].unit if a in vg.vars else "-", f"reference of '{a}'")
        if inv is not None:
            method = "closed-form"
            names = list(_inv_args(inv))
            if not names or names[0] != rel:
                raise InversionError(f"element '{el.name}': inverse inv__{rel}__{la} must take (p, {rel}, …), "
                                     f"takes (p, {', '.join(names)})")
            call = []
            for n in names[1:]:
                if n not in exprs or n == la:
                    raise InversionError(f"element '{el.name}': inverse inv__{rel}__{la} reads '{n}', which is no "
                                         f"other argument of relation '{rel}'")
                call.append(exprs[n])
            spec.env["_inv"] = jit(inv)
            spec.env["PP"] = el.params.as_tuple()
            spec.add(out_local, None, f"return _clip(_inv(PP, y_ref{''.join(', ' + c for c in call)}), p.lo, p.hi)")
        else:
            method, solve = self._solver(el, rel, fn, args, la, exprs, "y_ref", owner, spec, a, out_local)
            spec.env.update({"_f": jit(fn), "PP": el.params.as_tuple()})
            spec.add(out_local, None, "\n    ".join(solve + ["return _clip(a, p.lo, p.hi)"]))
        blk = spec.build("inversion-direct", el.name, f"direct inversion of {el.name}.{rel} for '{a}'")
        b = Block(name, DIRECT, el.name, rel, [a], self.ref_of[y], list(spec.measured), list(spec.held),
                  list(spec.dropped), method=method, element=blk)
        self._register(b, spec, {a: f"{name}.{out_local}"}, y)

    def _solver(self, el, rel, fn, args, la, exprs, target, owner, spec, a_q, out_local, *, fname="_f",
                pname="PP", res="a", bounds=("p.lo", "p.hi"), warm=True, tag=""):
        """Source lines setting ``res`` so that ``fname(pname, ...) == target``; the method used.

        An affine relation is solved by one exact secant step; any other by a Newton
        iteration on the relation itself, started from the previous output (``warm``)
        or from the scipy solution at a nominal point.
        """
        if la is None:
            raise InversionError(f"{owner}: path variable not found among the arguments of '{rel}'")  # pragma: no cover
        if any(local in el.groups for local, _ in args):
            raise InversionError(f"{owner}: relation '{rel}' takes a group of variables; it can only be distributed")
        p_el = el.params.as_tuple()
        affine = is_affine(fn, p_el, [loc for loc, _ in args], la)
        at0 = _call_expr(args, {**exprs, la: "0.0"})
        at1 = _call_expr(args, {**exprs, la: "1.0"})
        f0, slope = f"f0{tag}", f"slope{tag}"
        if affine:
            if el.kind in (CONVERSION_MONO, CONVERSION_MULTI, SOURCE):
                _warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse "
                      f"inv__{rel}__{la}: relation '{rel}' is affine in '{la}' and is solved by one exact "
                      "secant step", NumericInversionWarning)
            # f(a) = f0 + slope a: exact; a vanishing slope (a singular inverse) keeps a = 0
            return "affine", [f"{f0} = {fname}({pname}, {at0})",
                              f"{slope} = {fname}({pname}, {at1}) - {f0}",
                              f"{res} = 0.0",
                              f"if abs({slope}) > 1e-12:",
                              f"    {res} = ({target} - {f0}) / {slope}"]
        guess = scipy_check(fn, p_el, [loc for loc, _ in args], la, el.name, rel)
        _warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse inv__{rel}__{la}: relation "
              f"'{rel}' is solved for '{la}' by a Newton iteration (checked with scipy at a nominal point)",
              NumericInversionWarning)
        spec.params[f"guess{tag}"] = (guess, "start of the Newton iteration before the first sample")
        x, h = f"x{tag}", f"h{tag}"
        at_x = _call_expr(args, {**exprs, la: x})
        at_xh = _call_expr(args, {**exprs, la: f"{x} + {h}"})
        if warm:
            spec.discrete["prev"] = Var(self.vg.vars[a_q].unit if a_q in self.vg.vars else "-",
                                        "previous output (start of the Newton iteration)")
            spec.add("next_prev", [out_local], f"return {out_local}")
            start = [f"{x} = prev", f"if not ({x} - {x} == 0.0):", f"    {x} = p.guess{tag}"]
        else:
            start = [f"{x} = p.guess{tag}"]
        return "newton", start + [
            f"for _k in range({NEWTON_ITERS}):",
            f"    r = {fname}({pname}, {at_x}) - {target}",
            f"    {h} = 1e-7 * (1.0 + abs({x}))",
            f"    d = ({fname}({pname}, {at_xh}) - {target} - r) / {h}",
            "    if abs(d) < 1e-12:",
            "        break",  # singular: keep the last iterate, the clip below bounds it
            "    step = r / d",
            f"    {x} = _clip({x} - step, {bounds[0]}, {bounds[1]})",
            f"    if abs(step) <= 1e-10 * (1.0 + abs({x})):",
            "        break",
            f"{res} = {x}"]

    # --- estimators -----------------------------------------------------------------------------------
    def _estimate(self, t):
        """Qualified output of the estimator of tuning input ``t`` (None when it has no accumulation).

        Reading ``m`` itself in ``i_L,ref = i_O,ref / m`` closes a loop through the current
        controller (``m`` falls when ``i_L,ref`` rises): its gain is ``k_p i_L / u_h``
        and a fast current loop makes it unstable.  The estimator gives instead the
        value the tuning input takes at the equilibrium of its first accumulation,
        :math:`f_X(y_k, w, x) = 0` solved for ``y_k`` and inverted back to ``t`` —
        for a chopper on an inductor :math:`m = (u_{in} - R i)/u_{bus}` — from
        measurements that do not depend on the control output.
        """
        if t in self.estimators:
            return self.estimators[t]
        path = next(p for p in self.tpaths if p.tuning == t)
        nodes = path.nodes
        k = next((j for j, n in enumerate(nodes) if n.startswith("d:")), None)
        if k is None or k < 2:
            self.estimators[t] = None
            return None
        chain = nodes[:k]            # t, y1, ..., yk
        x = nodes[k + 1]
        vg = self.vg
        for j in range(1, len(chain)):
            el = self.g.elements[vg.vars[chain[j]].element]
            if chain[j - 1] not in [q for _, q in _rel_args(el, vg.vars[chain[j]].relation, vg)]:
                # the chain to the first accumulation crosses a coupling's sum: no closed-form equilibrium
                self.estimators[t] = None
                return None
        xel = self.g.elements[vg.vars[x].element]
        tinfo = vg.vars[t]
        name = self._unique(f"est_{tinfo.element}_{tinfo.local}")
        spec = BlockSpec(name)
        owner = f"estimator '{name}' of '{t}'"
        lines = []
        # equilibrium of the accumulation: d_x(y_k, w, x) = 0
        rel = f"d_{vg.vars[x].local}"
        fn = xel.relations[rel]
        args = _rel_args(xel, rel, vg)
        exprs, la = {}, None
        spec.inputs["x0"] = Var(vg.vars[x].unit, f"measurement of '{x}'")
        spec.feeds["x0"] = x
        spec.measured.append(x)
        for local, q in args:
            if q == chain[-1] and la is None:
                la, exprs[local] = local, "y0"
            elif q == x:
                exprs[local] = "x0"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w0_{local}", q, owner, compensation=False, required=True)
        spec.env.update({"_f0": jit(fn), "PP0": xel.params.as_tuple()})
        spec.params["lo"], spec.params["hi"] = (-INF, "unused lower bound"), (INF, "unused upper bound")
        _, solve = self._solver(xel, rel, fn, args, la, exprs, "0.0", owner, spec, chain[-1], "", fname="_f0",
                                pname="PP0", res="y0", warm=False, tag="0")
        lines += solve
        # back along the direct relations to the tuning input
        cur = "y0"
        for j in range(len(chain) - 1, 0, -1):
            y, a = chain[j], chain[j - 1]
            el = self.g.elements[vg.vars[y].element]
            r = vg.vars[y].relation
            args = _rel_args(el, r, vg)
            exprs, la = {}, None
            for local, q in args:
                if q == a and la is None:
                    la, exprs[local] = local, "_unknown"
                elif local == "t":
                    exprs[local] = "t"
                else:
                    exprs[local] = self._wire(spec, f"w{j}_{local}", q, owner, compensation=False, required=True)
            res = f"y{j}"
            inv = el.inverse(r, la)
            if inv is not None:
                names = list(_inv_args(inv))
                spec.env[f"_inv{j}"] = jit(inv)
                spec.env[f"PP{j}"] = el.params.as_tuple()
                call = "".join(", " + exprs[n] for n in names[1:])
                lines.append(f"{res} = _inv{j}(PP{j}, {cur}{call})")
            else:
                fnj = el.relations[r]
                spec.env.update({f"_f{j}": jit(fnj), f"PP{j}": el.params.as_tuple()})
                _, solve = self._solver(el, r, fnj, args, la, exprs, cur, owner, spec, a, "", fname=f"_f{j}",
                                        pname=f"PP{j}", res=res, warm=False, tag=str(j))
                lines += solve
            cur = res
        lo, hi = self._lim(t)
        spec.params["lo"], spec.params["hi"] = (lo, f"lower limit of '{t}'"), (hi, f"upper limit of '{t}'")
        out = f"{tinfo.local}_est"
        spec.internals[out] = Var(tinfo.unit, f"estimate of '{t}' at the equilibrium of '{x}'")
        spec.add(out, None, "\n    ".join(lines + [f"return _clip({cur}, p.lo, p.hi)"]))
        blk = spec.build("estimator", tinfo.element,
                         f"steady-state estimate of tuning input '{t}' from the equilibrium of '{x}'")
        b = Block(name, ESTIMATOR, tinfo.element, f"{xel.name}.{rel} = 0", [t], x, list(spec.measured),
                  list(spec.held), [], method="closed-form", element=blk)
        self.blocks.append(b)
        self.new_elements.append(blk)
        self.feeds.update({f"{name}.{kk}": v for kk, v in spec.feeds.items()})
        self.estimators[t] = f"{name}.{out}"
        return self.estimators[t]

    # --- distribution and weighting ----------------------------------------------------------------
    def _distribution(self, y, preds, el):
        vg = self.vg
        info = vg.vars[y]
        rel = info.relation
        group = _group_of(el, rel, vg, preds)
        parts = [(loc, vg.alias.get(f"{el.name}.{loc}", f"{el.name}.{loc}")) for loc in el.groups[group]]
        fn = el.relations[rel]
        if len(el.relation_args(rel)) != 1:
            raise InversionError(f"coupling '{el.name}': relation '{rel}' reads more than its branches; "
                                 "it cannot be distributed")
        p_el = el.params.as_tuple()
        n = len(parts)
        base = [0.0] * n
        f0 = fn(p_el, tuple(base))
        for j in range(n):
            one = list(base)
            one[j] = 1.0
            two = list(base)
            two[j] = 2.0
            s1, s2 = fn(p_el, tuple(one)) - f0, fn(p_el, tuple(two)) - f0
            if abs(s1 - 1.0) > 1e-9 or abs(s2 - 2.0) > 1e-9 or abs(f0) > 1e-12:
                raise InversionError(f"coupling '{el.name}': relation '{rel}' is not the sum of its branches; "
                                     "distribution needs y = Σ y_k")
        on = [(loc, q) for loc, q in parts if q in preds]
        off = [(loc, q) for loc, q in parts if q not in preds]
        name = self._unique(f"dist_{el.name}")
        spec = BlockSpec(name)
        owner = f"distribution '{name}' of '{el.name}'"
        spec.inputs["y_ref"] = Var(info.unit, f"reference of '{y}'")
        spec.feeds["y_ref"] = self.ref_of[y]
        rest = []
        for loc, q in off:
            rest.append(self._wire(spec, f"w_{loc}", q, owner, compensation=True))
        refs, ratios, free, criteria = [], [], [], {}
        for loc, q in on:
            kr, kk = (REFERENCE, q), (RATIO, q)
            if kr in self.supplies and kk in self.supplies:
                raise CriterionError(f"strategy '{self.strategy.name}' supplies both a ratio and a reference for "
                                     f"branch '{q}' of coupling '{el.name}'")
            if kr in self.supplies:
                spec.inputs[f"r_{loc}"] = Var(vg.vars[q].unit, f"reference of branch '{q}' from the strategy")
                spec.feeds[f"r_{loc}"] = self.supplies[kr]
                self.used_supplies.add(kr)
                refs.append(loc)
                criteria[q] = f"reference ← {self.supplies[kr]}"
            elif kk in self.supplies:
                spec.inputs[f"k_{loc}"] = Var("-", f"criterion k_D of branch '{q}' from the strategy")
                spec.feeds[f"k_{loc}"] = self.supplies[kk]
                self.used_supplies.add(kk)
                ratios.append(loc)
                criteria[q] = f"ratio ← {self.supplies[kk]}"
            else:
                free.append((loc, q))
        if len(on) >= 2 and not refs and not ratios:
            raise CriterionError(
                f"coupling '{el.name}' distributes the reference of '{y}' between {', '.join(q for _, q in on)}: "
                "no strategy supplies their criteria (give strategy=FixedRatio({branch: k_D, ...}) or a "
                "RuleBasedStrategy supplying 'ratio:<branch>' / 'reference:<branch>')")
        if len(free) > 1 or (free and ratios):
            raise CriterionError(
                f"coupling '{el.name}': no criterion for branch(es) {', '.join(q for _, q in free)} of '{y}' "
                f"(the strategy supplies {', '.join(sorted(criteria)) or 'nothing'}); give each branch a ratio, "
                "or leave exactly one branch free beside absolute references")
        if not free and not ratios:
            raise CriterionError(f"coupling '{el.name}': the strategy fixes every branch of '{y}' by an absolute "
                                 "reference; leave one branch to a ratio or free so that the sum is met")
        lines = ["rem = y_ref" + "".join(f" - {r}" for r in rest) + "".join(f" - r_{loc}" for loc in refs)]
        outputs = {}
        for loc, q in on:
            # branches of one coupling often share a local name (i_O of every chopper)
            out = f"{q.replace('.', '_')}_ref"
            spec.internals[out] = Var(vg.vars[q].unit, f"reference of branch '{q}'")
            lo, hi = self._lim(q)
            spec.params[f"lo_{loc}"] = (lo, f"lower limit of the reference of '{q}'")
            spec.params[f"hi_{loc}"] = (hi, f"upper limit of the reference of '{q}'")
            clip = f", p.lo_{loc}, p.hi_{loc})"
            body = list(lines)
            if loc in refs:
                body.append(f"return _clip(r_{loc}{clip}")
            elif loc in ratios:
                body.append("ks = " + " + ".join(f"k_{r}" for r in ratios))
                # criteria vanishing together state no preference: equal split
                body.append("if abs(ks) <= 1e-12:")
                body.append(f"    return _clip(rem / {float(len(ratios))}{clip}")
                body.append(f"return _clip(k_{loc} / ks * rem{clip}")
            else:
                body.append(f"return _clip(rem{clip}")
            spec.add(out, None, "\n    ".join(body))
            outputs[q] = f"{name}.{out}"
        blk = spec.build("inversion-distribution", el.name,
                         f"distribution of the reference of '{y}' between its branches (Σ k_D = 1)")
        b = Block(name, DISTRIBUTION, el.name, rel, [q for _, q in on], self.ref_of[y], list(spec.measured),
                  list(spec.held), list(spec.dropped), gains=criteria, element=blk)
        self._register(b, spec, outputs, y)

    def _weighting(self, x, cands):
        info = self.vg.vars[x]
        name = self._unique(f"wgt_{info.element}_{info.local}")
        spec = BlockSpec(name)
        criteria = {}
        terms = []
        missing = [f"'weight:{x}:{frm}'" for _, frm in cands if (WEIGHT, x, frm) not in self.supplies]
        if missing:
            raise CriterionError(f"variable '{x}' receives {len(cands)} references (from "
                                 f"{', '.join(str(f) for _, f in cands)}): weighting them needs the criteria "
                                 f"{', '.join(missing)}, which no strategy supplies")
        for j, (src, frm) in enumerate(cands, 1):
            key = (WEIGHT, x, frm)
            self.used_supplies.add(key)
            spec.inputs[f"y{j}"] = Var(info.unit, f"reference of '{x}' wanted by '{frm}'")
            spec.feeds[f"y{j}"] = src
            spec.inputs[f"k{j}"] = Var("-", f"weighting criterion k_W of the reference from '{frm}'")
            spec.feeds[f"k{j}"] = self.supplies[key]
            criteria[str(frm)] = f"weight ← {self.supplies[key]}"
            terms.append(j)
        ks = " + ".join(f"k{j}" for j in terms)
        num = " + ".join(f"k{j} * y{j}" for j in terms)
        out = f"{info.local}_ref"
        spec.internals[out] = Var(info.unit, f"weighted reference of '{x}'")
        spec.add(out, None, f"ks = {ks}\n    if abs(ks) < 1e-12:\n        return ({' + '.join(f'y{j}' for j in terms)})"
                            f" / {float(len(terms))}\n    return ({num}) / ks")
        blk = spec.build("inversion-weighting", info.element, f"weighting of the references of '{x}' (Σ k_W = 1)")
        b = Block(name, WEIGHTING, info.element, info.relation or info.local, [x], [s for s, _ in cands],
                  gains=criteria, element=blk)
        self.blocks.append(b)
        self.new_elements.append(blk)
        self.feeds.update({f"{name}.{k}": v for k, v in spec.feeds.items()})
        return f"{name}.{out}"

    def _register(self, b, spec, outputs, downstream):
        b.estimated = list(spec.estimated)
        self.blocks.append(b)
        self.new_elements.append(b.element)
        self.feeds.update({f"{b.name}.{k}": v for k, v in spec.feeds.items()})
        for q, src in outputs.items():
            self.cand.setdefault(q, []).append((src, downstream))
            if b.kind != CONTROLLER:
                self._enclose(q, self.loop_time.get(downstream))


def _rel_args(el, rel, vg):
    out = []
    for local in el.relation_args(rel):
        if local == "t":
            out.append(("t", "t"))
        elif local in el.groups:
            out.append((local, None))
        else:
            out.append((local, vg.alias.get(f"{el.name}.{local}", f"{el.name}.{local}")))
    return out


def _group_of(el, rel, vg, preds):
    if rel is None:
        return None
    for local in el.relation_args(rel):
        if local in el.groups:
            members = {vg.alias.get(f"{el.name}.{m}", f"{el.name}.{m}") for m in el.groups[local]}
            if set(preds) <= members:
                return local
    return None


def _warn(message: str, category: type[Warning]) -> None:
    """Warn at the caller's line, outside this package (the call of `derive_control`)."""
    import os
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    level, frame = 2, sys._getframe(1)
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _call_expr(args, exprs):
    return ", ".join(exprs[local] for local, _ in args)


def _var_local(q):
    return q.split(".", 1)[1] if "." in q else q


def _inv_args(inv):
    import inspect
    return list(inspect.signature(inv).parameters)[1:]


def _initial(graph, q):
    el, _, local = q.partition(".")
    return float(graph.elements[el].initial_state().get(local, 0.0))
