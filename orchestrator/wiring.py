"""The wiring of a system: every connection, logged signal and interlock resolved against the FMUs' model
descriptions, checked (all problems at once, one line each), ordered by direct feedthrough, and turned into
the tables the drivers execute (``drivers.py`` describes them)."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from . import drivers, fmi3, units
from .fmu import FMUError, LoadedFMU

COUPLINGS = drivers.COUPLINGS
# FMI 2.0 types the loop moves; Enumeration values travel through the Integer functions
TYPES = {"Real": drivers.REAL, "Integer": drivers.INTEGER, "Enumeration": drivers.INTEGER,
         "Boolean": drivers.BOOLEAN}
# FMI 3.0 types the loop moves, through the adapter's FMI 2.0 functions (``fmi3.py``)
TYPES3 = {"Float64": drivers.REAL, "Int32": drivers.INTEGER, "Boolean": drivers.BOOLEAN}
DTYPES = {drivers.REAL: np.float64, drivers.INTEGER: np.int32, drivers.BOOLEAN: np.bool_}
BREAK_HINT = ("break it with 'delay: true' on one of these connections or 'coupling_scheme: jacobi' for "
              "every connection, or solve it at each point with 'algebraic_loops: {iterations: N, tolerance: x}'")


LOOP_DEFAULTS = {"iterations": 20, "tolerance": 1e-10}  # algebraic_loops without its keys


class WiringError(ValueError):
    """Connections that cannot work: unknown FMU or variable, wrong causality or type, loop, double driver.
    ``problems``: one line each."""

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


def split(ref: str) -> tuple[str, str]:
    name, dot, var = ref.partition(".")
    if not dot:
        raise WiringError(f"'{ref}' is not of the form fmu.variable")
    return name, var


class Wiring:
    """Connection tables for the drivers, from loaded (not yet instantiated) FMUs."""

    def __init__(self, system, fmus: dict[str, LoadedFMU]):
        self.system, self.fmus = system, fmus
        self.index = {name: k for k, name in enumerate(fmus)}
        self.excitation_index = {name: k for k, name in enumerate(system.excitations)}
        problems: list[str] = []
        self.period = self._periods(system, fmus, problems)
        self.n_inner, self.fast = self._rates(system, fmus, problems)
        if self.n_inner > 1 and self.period.max(initial=1) > 1:
            problems.append("FMUs step faster and slower than tau in one run: give every FMU a step of tau/N, "
                            "or every FMU a step of N tau")
        resolved = []
        for c in system.connections:
            try:
                resolved.append(self._resolve(c))
            except (WiringError, FMUError) as e:
                problems.append(str(e))
        self._check_single_driver(resolved, problems)
        self.order = self._order(resolved, problems)
        logged = self._signal_table([r for r in system.log if r not in self.excitation_index], "log", problems)
        self.log_table = {ref: (-1, self.excitation_index[ref], drivers.REAL) if ref in self.excitation_index
                          else logged[ref] for ref in system.log if ref in self.excitation_index or ref in logged}
        self.interlock_refs = self._signal_table([ref for il in system.interlocks for ref in (il.signal, il.minus)
                                                  if ref is not None], "interlock", problems)
        self._hold_in_loops(problems)
        if problems:
            raise WiringError(problems)

    @staticmethod
    def _steps(system, fmus, problems) -> tuple[dict, dict]:
        """fmus.NAME.step -> (rates: steps per tau, periods: points per step), each N >= 1 an integer."""
        rates, periods = {}, {}
        for name, step in system.steps.items():
            faster, slower = (system.tau / step, step / system.tau) if step > 0 else (0, 0)
            if name not in fmus:
                problems.append(f"step given for unknown FMU '{name}'")
            elif abs(faster - round(faster)) < 1e-9 and round(faster) >= 1:
                rates[name] = int(round(faster))
            elif abs(slower - round(slower)) < 1e-9 and round(slower) >= 2:
                periods[name] = int(round(slower))
            else:
                problems.append(f"FMU '{name}': step {step!r} s must be tau/N or N tau for an integer N "
                                f"(tau = {system.tau} s)")
        return rates, periods

    def _periods(self, system, fmus, problems) -> np.ndarray:
        periods = self._steps(system, fmus, [])[1]
        return np.array([periods.get(name, 1) for name in fmus], dtype=np.int64)

    def _rates(self, system, fmus, problems) -> tuple[int, np.ndarray]:
        rates = dict(system.rates, **self._steps(system, fmus, problems)[0])
        for name, rate in rates.items():
            if name not in fmus:
                problems.append(f"rate given for unknown FMU '{name}'")
            elif not (isinstance(rate, int) and rate >= 1):
                problems.append(f"FMU '{name}': rate must be a positive integer, got {rate!r}")
        valid = {n: r for n, r in rates.items() if n in fmus and isinstance(r, int) and r >= 1}
        distinct = {valid.get(name, 1) for name in fmus}
        inner = max(distinct)
        if distinct - {1, inner}:
            problems.append(f"one inner rate per run: FMUs step at tau or tau/{inner}, not at {sorted(distinct)}")
        return inner, np.array([int(valid.get(name, 1) > 1) for name in fmus], dtype=np.int64)

    def _variable(self, ref: str, causality: str | None, what: str):
        name, var = split(ref)
        if name not in self.fmus:
            raise WiringError(f"{what} names unknown FMU '{name}' in '{ref}' (FMUs: {', '.join(self.fmus)})")
        v = self.fmus[name].variable(var)
        if causality and v.causality != causality:
            raise WiringError(f"'{ref}' is a{'n' if v.causality[0] in 'aeiou' else ''} {v.causality}, "
                              f"a connection needs an {causality} there")
        if self.fmus[name].is_fmi3 and fmi3.unsupported(v):
            raise WiringError(f"{what}: '{ref}' is {fmi3.unsupported(v)}")
        if not self.fmus[name].is_fmi3 and v.type not in TYPES:
            raise WiringError(f"{what}: '{ref}' is {v.type}; only Real, Integer, Boolean and Enumeration "
                              f"variables are {'logged' if what == 'log' else 'connected'}")
        return name, v

    def _type(self, name: str, v) -> int:
        """The loop's type of an FMU's variable (REAL, INTEGER, BOOLEAN)."""
        return (TYPES3 if self.fmus[name].is_fmi3 else TYPES)[v.type]

    def _resolve(self, c) -> dict:
        where = f"{c.source} -> {c.target}"
        dst_fmu, dst = self._variable(c.target, "input", "connection")
        dst_interpolates = self.fmus[dst_fmu].can_interpolate_inputs
        if c.source in self.excitation_index:
            kind, src_fmu, src, order, src_type, best = drivers.EXCITATION, c.source, None, 1, drivers.REAL, "exact"
        else:
            src_fmu, src = self._variable(c.source, "output", "connection")
            kind, order, src_type = drivers.FMU_OUTPUT, min(self.fmus[src_fmu].max_output_derivative_order, 2), \
                self._type(src_fmu, src)
            best = "exact" if order > 0 else "extrapolate"
        dst_type = self._type(dst_fmu, dst)
        if c.delay and kind == drivers.EXCITATION:
            raise WiringError(f"{where}: delay: an excitation is known at every point; delay FMU outputs only")
        delay = bool(c.delay or (self.system.coupling_scheme == "jacobi" and kind == drivers.FMU_OUTPUT))
        scale, offset = float(c.scale), float(c.offset)
        if c.units == "convert":
            if kind == drivers.EXCITATION:
                raise WiringError(f"{where}: units: convert needs two FMU ends; give scale: and offset:")
            try:
                s, o = units.conversion(self.fmus[src_fmu].description, getattr(src, "unit", None),
                                        self.fmus[dst_fmu].description, getattr(dst, "unit", None))
            except ValueError as e:
                raise WiringError(f"{where}: {e}") from None
            scale, offset = scale * s, scale * o + offset
        if src_type != dst_type and not c.convert:
            raise WiringError(f"{where}: {src.type if src else 'Real'} into {dst.type}; add 'convert: true' to "
                              f"the connection to convert (Real to Integer rounds, to Boolean: non-zero is true)")
        discrete = src_type != drivers.REAL or dst_type != drivers.REAL
        coupling = c.coupling or (best if dst_interpolates and not discrete and not delay else "hold")
        if coupling not in COUPLINGS:
            raise WiringError(f"coupling '{coupling}' of {where} is not one of {list(COUPLINGS)}")
        if coupling != "hold" and self.fmus[dst_fmu].is_fmi3:
            raise WiringError(f"{c.target}: FMU '{dst_fmu}' is FMI 3.0, whose co-simulation has no input "
                              f"derivatives; use coupling: hold")
        if coupling != "hold" and not dst_interpolates:
            raise WiringError(f"{c.target}: FMU '{dst_fmu}' cannot interpolate inputs (canInterpolateInputs is "
                              f"false); use coupling: hold")
        if coupling != "hold" and (discrete or delay):
            raise WiringError(f"{where}: coupling {coupling} needs a Real connection without delay; use hold")
        if coupling == "exact" and order == 0:
            raise WiringError(f"{where}: FMU '{src_fmu}' provides no output derivatives "
                              f"(maxOutputDerivativeOrder = 0); use coupling: extrapolate")
        general = discrete or delay or scale != 1.0 or offset != 0.0
        if delay and (self.fast[self.index[dst_fmu]] or self.fast[self.index[src_fmu]]) and self.n_inner > 1:
            raise WiringError(f"{where}: a delayed connection cannot touch an FMU of the fast group (rate > 1)")
        return {"explicit_coupling": c.coupling is not None, "kind": drivers.GENERAL if general else kind,
                "source_kind": kind, "src_fmu": src_fmu, "src": src,
                "dst_fmu": dst_fmu, "dst": dst, "coupling": coupling, "order": order if coupling == "exact" else 0,
                "source": c.source, "target": c.target, "src_type": src_type, "dst_type": dst_type,
                "delay": delay, "scale": scale, "offset": offset}

    @staticmethod
    def _check_single_driver(resolved: list[dict], problems: list[str]) -> None:
        seen: dict[str, str] = {}
        for r in resolved:
            if r["target"] in seen:
                problems.append(f"input {r['target']} is driven twice: by {seen[r['target']]} and {r['source']}")
            seen.setdefault(r["target"], r["source"])

    def _order(self, resolved: list[dict], problems: list[str]) -> list[dict]:
        """Topological order of the connections by the FMUs' declared direct feedthrough (an output without
        declared dependencies depends on every input, FMI 2.0); a delayed connection depends on nothing."""
        feeds = {name: fmu.feedthrough() for name, fmu in self.fmus.items()}
        by_target = {r["target"]: k for k, r in enumerate(resolved)}
        needs: list[set[int]] = []
        for r in resolved:
            deps: set[int] = set()
            if r["source_kind"] == drivers.FMU_OUTPUT and not r["delay"]:
                for inp in feeds[r["src_fmu"]].get(r["src"].name, set()):
                    k = by_target.get(f"{r['src_fmu']}.{inp}")
                    if k is not None:
                        deps.add(k)
            needs.append(deps)
        done: list[int] = []
        self.loops: list[tuple[int, int]] = []  # (first, last + 1) in the order: loops iterated at each point
        remaining = set(range(len(resolved)))
        while remaining:
            ready = sorted(k for k in remaining if needs[k] <= set(done))
            if ready:
                done.append(ready[0])
                remaining.discard(ready[0])
                continue
            loops = self._loops(needs, remaining)
            block = next((m for m in loops if all(needs[k] <= set(done) | set(m) for k in m)), None)
            if not self.system.loop_solver or block is None:
                problems += [f"algebraic loop through direct feedthrough: "
                             f"{', '.join(resolved[k]['source'] + ' -> ' + resolved[k]['target'] for k in m)}; "
                             f"{BREAK_HINT}" for m in loops]
                break
            self.loops.append((len(done), len(done) + len(block)))
            done += block
            remaining -= set(block)
        return [resolved[k] for k in done]

    @staticmethod
    def _loops(needs, remaining) -> list[list[int]]:
        """The algebraic loops among the remaining connections: strongly connected sets, each sorted."""
        rows = [(k, d) for k in remaining for d in needs[k] if d in remaining]
        n = max(remaining) + 1
        graph = csr_matrix((np.ones(len(rows)), ([k for k, _ in rows], [d for _, d in rows])), shape=(n, n))
        _, labels = connected_components(graph, directed=True, connection="strong")
        members = [sorted(k for k in remaining if labels[k] == label)
                   for label in sorted({labels[k] for k in remaining})]
        return [m for m in members if len(m) > 1 or m[0] in needs[m[0]]]

    def _hold_in_loops(self, problems: list[str]) -> None:
        """A connection of an iterated loop is held (its value changes from pass to pass: no slope)."""
        for first, last in self.loops:
            for r in self.order[first:last]:
                if r["coupling"] != "hold" and r["explicit_coupling"]:
                    problems.append(f"{r['source']} -> {r['target']}: a connection of an iterated algebraic loop "
                                    f"is coupling: hold, not {r['coupling']}")
                elif self.fast[self.index[r["dst_fmu"]]]:
                    problems.append(f"{r['source']} -> {r['target']}: an iterated algebraic loop cannot touch an "
                                    f"FMU of the fast group (rate > 1)")
                r["coupling"], r["order"] = "hold", 0

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """(first op, last op + 1, iterate) covering the order, and (iterations, tolerance) of the loops."""
        bounds, at = [], 0
        for first, last in self.loops:
            bounds += [(at, first, 0), (first, last, 1)]
            at = last
        bounds.append((at, len(self.order), 0))
        solver = {**LOOP_DEFAULTS, **(self.system.loop_solver or {})}
        limits = np.array([float(solver["iterations"]), float(solver["tolerance"])])
        return np.array([b for b in bounds if b[1] > b[0]] or [(0, 0, 0)], dtype=np.int64).reshape(-1, 3), limits

    def _signal_table(self, refs: list[str], what: str, problems: list[str]) -> dict[str, tuple[int, int, int]]:
        """ref -> (FMU index, value reference, type) of variables the loop reads."""
        table = {}
        for ref in refs:
            try:
                name, v = self._variable(ref, None, what)
                table[ref] = (self.index[name], v.valueReference, self._type(name, v))
            except (WiringError, FMUError) as e:
                problems.append(str(e))
        return table

    def interlock_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(fmu, vr, fmu2, vr2, action, type, type2) per interlock, and (limit, points in a row) per interlock."""
        table = np.zeros((len(self.system.interlocks), 7), dtype=np.int64)
        limits = np.zeros((len(self.system.interlocks), 2))
        for m, il in enumerate(self.system.interlocks):
            a = self.interlock_refs[il.signal]
            b = (0, -1, 0) if il.minus is None else self.interlock_refs[il.minus]
            table[m] = (a[0], a[1], b[0], b[1], drivers.ABORT if il.action == "abort" else drivers.WARN, a[2], b[2])
            limits[m] = il.limit, round(il.window / self.system.tau) + 1
        return table, limits

    def log_columns(self) -> list[str]:
        """The log's columns: every logged signal, in order (an excitation: fmu -1 in the log table)."""
        return list(self.log_table)

    def typed_columns(self, log: np.ndarray, rows: int, copy: bool) -> dict[str, np.ndarray]:
        """The logged columns, each with its FMI type (the loop logs every value as a float64)."""
        columns = {}
        for j, (ref, (_, _, kind)) in enumerate(self.log_table.items()):
            column = log[:rows, j]
            columns[ref] = column.astype(DTYPES[kind]) if kind != drivers.REAL else column.copy() if copy else column
        return columns

    def tables(self):
        """(ops, log_vars) of the Real fast path, see ``general_tables`` for the rest."""
        ops = np.zeros((len(self.order), 8), dtype=np.int64)
        for j, r in enumerate(self.order):
            src = self.excitation_index[r["src_fmu"]] if r["source_kind"] == drivers.EXCITATION \
                else self.index[r["src_fmu"]]
            dst = self.index[r["dst_fmu"]]
            inner = 0 if not self.fast[dst] else 2 if r["source_kind"] == drivers.FMU_OUTPUT and self.fast[src] else 1
            ops[j] = (r["kind"], src, -1 if r["src"] is None else r["src"].valueReference, dst,
                      r["dst"].valueReference, COUPLINGS[r["coupling"]], r["order"], inner)
        log_vars = np.array(list(self.log_table.values()), dtype=np.int64).reshape(-1, 3)
        return ops, log_vars

    def general_tables(self):
        """Per op: typed = (source type, target type, source kind, delayed), gains = (scale, offset), refresh =
        the points between two refreshes (the larger period of its ends); delayed: the ops whose source is read
        before any input is set (``delay``)."""
        typed = np.array([(r["src_type"], r["dst_type"], r["source_kind"], int(r["delay"])) for r in self.order],
                         dtype=np.int64).reshape(-1, 4)
        gains = np.array([(r["scale"], r["offset"]) for r in self.order], dtype=np.float64).reshape(-1, 2)
        delayed = np.array([j for j, r in enumerate(self.order) if r["delay"]], dtype=np.int64)
        refresh = np.array([max(self.period[self.index[r["dst_fmu"]]], 1 if r["source_kind"] == drivers.EXCITATION
                                else self.period[self.index[r["src_fmu"]]]) for r in self.order], dtype=np.int64)
        return typed, gains, delayed, refresh

    def describe(self) -> list[dict]:
        """The resolved connections, in execution order (for run.json)."""
        return [{"from": r["source"], "to": r["target"], "coupling": r["coupling"], "order": r["order"],
                 **({"delay": True} if r["delay"] else {}),
                 **({"scale": r["scale"], "offset": r["offset"]} if (r["scale"], r["offset"]) != (1.0, 0.0) else {}),
                 **({"types": f"{r['src'].type if r['src'] else 'Real'} -> {r['dst'].type}"}
                    if r["src_type"] != r["dst_type"] else {})}
                for r in self.order]
