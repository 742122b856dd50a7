"""One parameter convention for every node: declarative specs, declared and validated in one place.

A node lists its parameters as :class:`Param` specs and calls :func:`declare_params` once::

    PARAMS = (
        Param("rate_hz", 50.0, "ticks per second of wall time", low=1.0, high=1000.0,
              applies="at the next tick"),
        Param("mode", "lockstep", "lockstep or realtime", choices=("lockstep", "realtime"), read_only=True),
    )
    values = declare_params(self, PARAMS)

Each spec becomes a ``ParameterDescriptor`` (description, type, integer/floating-point range,
``additional_constraints`` naming the choices and when a run-time change takes effect,
read-only flag), and one ``add_on_set_parameters_callback`` validates every set, at declaration
(``-p name:=value`` overrides) and at run time (``ros2 param set``), refusing bad values with a
reason that names the parameter. An invalid override at start-up makes the node exit 2 with one
line (``_node_main.run_node``); one the node does not declare is warned about, naming the closest
declared name (:func:`warn_undeclared`), and ignored; a ``--params-file`` that cannot be read is
named in one line before rcl sees it (:func:`params_file_problem`).
"""

from __future__ import annotations

import difflib
import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)

__all__ = ["Param", "declare_params", "declared_specs", "check_value", "undeclared_overrides", "warn_undeclared",
           "params_files", "params_file_problem"]

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


@dataclass(frozen=True)
class Param:
    """One node parameter. The type is the default's (``array_of`` for list parameters)."""

    name: str
    default: object
    description: str
    low: float | None = None  # inclusive unless low_open
    high: float | None = None  # inclusive unless high_open
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    read_only: bool = False
    array_of: type | None = None  # element type of a list parameter (str, float, int)
    applies: str = ""  # when a run-time change takes effect (read-only parameters: never)
    output: bool = False  # written by the node to show a result (e.g. ω), not a setting: no parameter file sets it

    @property
    def ptype(self) -> int:
        if self.array_of is not None:
            return {str: ParameterType.PARAMETER_STRING_ARRAY, float: ParameterType.PARAMETER_DOUBLE_ARRAY,
                    int: ParameterType.PARAMETER_INTEGER_ARRAY}[self.array_of]
        return _TYPES[type(self.default)]

    def interval(self) -> str:
        lb = "(" if self.low_open else "["
        hb = ")" if self.high_open else "]"
        return f"{lb}{self.low}, {self.high}{hb}"

    def descriptor(self) -> ParameterDescriptor:
        extra = []
        if self.choices:
            extra.append("one of: " + ", ".join(str(c) for c in self.choices))
        if self.low is not None and (self.low_open or self.high_open):
            extra.append(f"in {self.interval()}")
        if self.output:
            extra.append("the node's output, not a setting")
        else:
            extra.append("read-only (fixed at start-up)" if self.read_only else
                         f"run-time changes take effect {self.applies or 'immediately'}")
        d = ParameterDescriptor(name=self.name, description=self.description, type=self.ptype,
                                read_only=self.read_only, additional_constraints="; ".join(extra))
        if self.low is not None and self.array_of is None:
            if isinstance(self.default, int) and not isinstance(self.default, bool):
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(self.low), to_value=float(self.high),
                                                             step=0.0)]
        return d


def check_value(spec: Param, value) -> str | None:
    """None if ``value`` is valid for ``spec``, else the reason (naming the parameter)."""
    name = spec.name
    if spec.array_of is not None:
        if value is None:  # a list parameter declared without elements (rclpy: uninitialized)
            return None
        if not isinstance(value, (list, tuple)) and not hasattr(value, "tolist"):
            return f"{name} must be a list of {spec.array_of.__name__}, got {value!r}"
        items = value.tolist() if hasattr(value, "tolist") else list(value)
        for i, v in enumerate(items):
            if spec.array_of is float:
                ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            else:
                ok = isinstance(v, spec.array_of) and not isinstance(v, bool)
            if not ok:
                what = "finite numbers" if spec.array_of is float else f"{spec.array_of.__name__} values"
                return f"{name} must be a list of {what}, got {v!r} at index {i}"
        return None
    kind = type(spec.default)
    if kind is bool:
        return None if isinstance(value, bool) else f"{name} must be true or false, got {value!r}"
    if kind is int:
        if not isinstance(value, int) or isinstance(value, bool):
            return f"{name} must be an integer, got {value!r}"
    elif kind is float:
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            return f"{name} must be a finite number, got {value!r}"
    elif kind is str and not isinstance(value, str):
        return f"{name} must be a string, got {value!r}"
    if spec.choices is not None and value not in spec.choices:
        return f"{name} must be one of {', '.join(str(c) for c in spec.choices)}, got {value!r}"
    if spec.low is not None:
        lo_ok = value > spec.low if spec.low_open else value >= spec.low
        hi_ok = value < spec.high if spec.high_open else value <= spec.high
        if not (lo_ok and hi_ok):
            return f"{name} must be in {spec.interval()}, got {value!r}"
    return None


#: the specs declare_params declared on each live node
_SPECS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def declared_specs(node) -> dict[str, Param]:
    """The :class:`Param` specs :func:`declare_params` declared on ``node``, by name."""
    return dict(_SPECS.get(node, {}))


class ParamValues:
    """Current values of a node's declared parameters: ``values.rate_hz`` or ``values["rate_hz"]``."""

    def __init__(self, node, specs: Sequence[Param]):
        self._node = node
        self._specs = {s.name: s for s in specs}

    def __getitem__(self, name: str):
        from rclpy.exceptions import ParameterUninitializedException

        if name not in self._specs:
            raise KeyError(name)
        try:
            value = self._node.get_parameter(name).value
        except ParameterUninitializedException:  # a list parameter declared without elements
            return []
        return list(value) if self._specs[name].array_of is not None else value

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def declare_params(node, specs: Sequence[Param],
                   extra_check: Callable[[str, object], str | None] | None = None) -> ParamValues:
    """Declare ``specs`` on ``node`` and validate every later set of them.

    ``extra_check(name, value)`` may refuse a value for reasons beyond the spec (e.g. a parameter that
    cannot change once a run has started); it returns the reason or None.
    """
    by_name = {s.name: s for s in specs}

    def on_set(params):
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            reason = check_value(spec, p.value)
            if reason is None and extra_check is not None:
                reason = extra_check(p.name, p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    _SPECS.setdefault(node, {}).update(by_name)
    for spec in specs:
        default = list(spec.default) if spec.array_of is not None else spec.default
        if spec.array_of is not None and not default:
            from rclpy.parameter import Parameter

            node.declare_parameter(spec.name, Parameter.Type(spec.ptype), spec.descriptor())
        else:
            node.declare_parameter(spec.name, default, spec.descriptor())
    return ParamValues(node, specs)


def undeclared_overrides(node) -> list[tuple[str, str | None]]:
    """The parameters given to ``node`` at start-up (``-p`` or a params file, as rcl resolved them for its name
    and namespace) that it does not declare, each with the closest declared name (None if it declares none)."""
    # rclpy keeps the start-up overrides only in this attribute; it has no public accessor for them
    given = getattr(node, "_parameter_overrides", {}) or {}
    declared = list(node.list_parameters([], 0).names)
    out = []
    for name in sorted(set(given) - set(declared)):
        closest = difflib.get_close_matches(name, declared, n=1, cutoff=0.0)
        out.append((name, closest[0] if closest else None))
    return out


def warn_undeclared(node) -> None:
    """One warning per parameter given at start-up that ``node`` does not declare (it is ignored)."""
    for name, closest in undeclared_overrides(node):
        if closest is None:
            hint = ""
        elif difflib.SequenceMatcher(None, name, closest).ratio() >= 0.6:
            hint = f"; did you mean {closest!r}?"
        else:
            hint = f" (the closest declared name is {closest!r})"
        node.get_logger().warning(f"parameter {name!r} is not a parameter of node {node.get_fully_qualified_name()} "
                                  f"and is ignored{hint}")


def params_files(argv) -> list[str]:
    """The files given with ``--params-file`` in the ROS arguments of ``argv``."""
    files, in_ros_args = [], False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def params_file_problem(path: str) -> str | None:
    """Why rcl could not read the parameters file ``path`` (one line naming it), or None. (rcl's own parser
    has rules of its own beyond YAML; run_node reports what it refuses from its error.)"""
    import yaml

    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        return f"cannot read parameters file {path}: {exc.strerror or exc}"
    except UnicodeDecodeError as exc:
        return f"cannot read parameters file {path}: not UTF-8 text ({exc.reason})"
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        return f"parameters file {path} is not valid YAML{where}: {problem}"
    if not isinstance(doc, dict):
        return f"parameters file {path} must map node names to {{ros__parameters: ...}}"
    return None
