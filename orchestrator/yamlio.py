"""Reading scenario YAML safely: numbers as engineers write them, no duplicate keys, bounded size (no alias
"billion laughs", no document that would take the machine's memory), ``extends`` and ``--set``."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ScenarioError
from .input_files import read_text
from .schema import upgrade

MAX_FILE_BYTES = 16 << 20    # a scenario file is a few kB; a record belongs in its own file
MAX_VALUES = 1_000_000       # values after aliases are expanded
ANCHORS_PREFIX = "x-"        # top-level keys that only hold YAML anchors (as in Docker Compose files)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """YAML 1.1 reads 1e-9 (no dot) as a string; engineers write it everywhere: read it as the number."""


def _mapping_without_duplicates(loader, node, deep=False):
    """A mapping whose own keys are unique; YAML merge keys (``<<: *defaults``) give the keys it does not."""
    keys = set()
    own = [(k, v) for k, v in node.value if k.tag != "tag:yaml.org,2002:merge"]
    for key_node, _ in own:
        if not isinstance(key_node, yaml.ScalarNode):  # "? [a, b]": a key that is a list or a mapping
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(None, None, f"a key must be a name or a number, not a "
                                                    f"{'list' if isinstance(key_node, yaml.SequenceNode) else 'mapping'}",
                                                    mark)
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key '{key}' (line {mark.line + 1})", mark)
        keys.add(key)
    loader.flatten_mapping(node)  # the merged keys first, then the own ones: the own ones win
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_duplicates)
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(
    r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|[0-9][0-9_]*[eE][-+]?[0-9]+|\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$"),
    list("-+0123456789."))


def expanded_size(value: Any) -> int:
    """How many values ``value`` holds once every alias is expanded (computed without expanding: shared
    nodes are counted once and multiplied). Raises ValueError for a document that contains itself."""
    sizes: dict[int, int | None] = {}
    stack: list[tuple[Any, bool]] = [(value, False)]  # iterative: a deeply nested document is no problem
    while stack:
        node, children_done = stack.pop()
        if not isinstance(node, (dict, list)):
            continue
        items = list(node.values()) if isinstance(node, dict) else node
        if children_done:
            sizes[id(node)] = 1 + sum(sizes.get(id(c), 1) if isinstance(c, (dict, list)) else 1 for c in items)
            if sizes[id(node)] > MAX_VALUES:
                return sizes[id(node)]
            continue
        if id(node) in sizes:
            if sizes[id(node)] is None:
                raise ValueError("the document contains itself (a recursive alias)")
            continue
        sizes[id(node)] = None
        stack.append((node, True))
        stack += [(c, False) for c in items if isinstance(c, (dict, list))]
    return sizes.get(id(value), 1)


def parse(text: str, where: str) -> Any:
    """YAML text -> data, or one line naming ``where`` and the problem."""
    try:
        data = yaml.load(text, Loader=_Loader)
        size = expanded_size(data)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        raise ScenarioError([f"{where}:{at} malformed YAML: {getattr(e, 'problem', None) or e}"]) from None
    except (ValueError, RecursionError) as e:
        raise ScenarioError([f"{where}: refused: {e if isinstance(e, ValueError) else 'nested too deeply'}"]) from None
    if size > MAX_VALUES:
        raise ScenarioError([f"{where}: refused: the document expands to more than {MAX_VALUES:,} values "
                             f"(aliases repeating aliases?)"])
    return data


def apply_set(data: dict, assignment: str) -> None:
    """``a.b.c=value``: set a value at a dotted path (list items by index), creating mappings as needed."""
    path, eq, value = assignment.partition("=")
    if not eq or not path:
        raise ScenarioError([f"--set {assignment!r}: expected dotted.path=value"])
    keys = path.split(".")
    if not all(keys):
        raise ScenarioError([f"--set {path}: an empty key in the dotted path"])
    node: Any = data
    for depth, key in enumerate(keys[:-1]):
        if isinstance(node, list):
            try:
                node = node[int(key)]
            except (ValueError, IndexError):
                raise ScenarioError([f"--set {path}: '{key}' is not an index of the list at "
                                     f"{'.'.join(keys[:depth]) or 'top'}"]) from None
        else:
            node = node.setdefault(key, {})
        if not isinstance(node, (dict, list)):
            raise ScenarioError([f"--set {path}: {'.'.join(keys[:depth + 1])} is a scalar"])
    last = keys[-1]
    parsed = parse(value, f"--set {path}") if value.strip() else ""
    if isinstance(node, list):
        try:
            node[int(last)] = parsed
        except (ValueError, IndexError):
            raise ScenarioError([f"--set {path}: '{last}' is not an index of the list"]) from None
    else:
        if isinstance(node, dict) and changes_kind(tuple(keys[:-1]), node, {last: parsed}):
            node.clear()  # another kind of entry: the old kind's keys do not belong to it
        node[last] = parsed


def kind_keys(path: tuple) -> tuple:
    """The keys that say what kind of entry sits at this path: an excitation's type, an FMU's model or fmu, the
    benchmark's excitation entry's type."""
    if len(path) == 2 and path[0] in ("excitations", "fmus"):
        return ("type",) if path[0] == "excitations" else ("model", "fmu")
    return ("type",) if tuple(path) == ("benchmark", "excitation") else ()


def changes_kind(path: tuple, base: dict, override: dict) -> bool:
    """Whether ``override`` makes the entry at ``path`` another kind (then it replaces the entry: merged, the old
    kind's keys would stay, refused by the new kind or silently kept)."""
    keys = kind_keys(path)
    new = {k: override[k] for k in keys if k in override}
    return bool(new) and new != {k: base[k] for k in keys if k in base}


def kind_changes_first(sets) -> list[str]:
    """--set assignments with those that change an entry's kind first: ``excitations.g.type=chirp`` clears the
    entry, whatever the order the assignments of its new keys were given in."""
    def changes(s):
        *path, last = s.partition("=")[0].split(".")
        return last in kind_keys(tuple(path))
    return sorted(sets, key=lambda s: not changes(s))


def merge(base: dict, override: dict, _path: tuple = ()) -> dict:
    """``override`` deep-merged over ``base`` (mappings merge, anything else replaces; an entry that the override
    makes another kind, ``changes_kind``, is replaced)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        here = (*_path, key)
        if isinstance(value, dict) and isinstance(out.get(key), dict) and not changes_kind(here, out[key], value):
            out[key] = merge(out[key], value, here)
        else:
            out[key] = copy.deepcopy(value)
    return out


MAP_KEYS = {"description", "scenario", "x", "y", "controllers"}  # a map file (robustness.py)
FILE_KINDS = {  # kind: (the command that takes it, what it needs)
    "scenario": ("rths run", "fmus: (or a benchmark: block), excitations:, connections:, log: ... "
                             "(docs/scenarios.md)"),
    "sweep": ("rths sweep", "matrix: (benchmark keys, each with a list of values), and optionally benchmark:, "
                            "scenario:, perturbations: (rths sweep --help)"),
    "map": ("rths map", "x: and y: ({key: a dotted scenario key, values: [...]}) and controllers:, and optionally "
                        "scenario: (rths map --help)"),
}


def _marks() -> dict[str, set]:
    """The top-level keys only a file of that kind has (a sweep and a scenario share benchmark:, ...)."""
    from .schema import SCENARIO, SWEEP
    keys = {"scenario": set(SCENARIO.fields), "sweep": set(SWEEP.fields), "map": MAP_KEYS}
    return {kind: own - set().union(*(k for other, k in keys.items() if other != kind)) for kind, own in keys.items()}


def kind_of(data: dict, expected: str) -> str:
    """The kind of file these top-level keys make: ``expected`` if they hold one of its own keys (or none of any
    kind's), else the kind whose own keys they hold."""
    marks = _marks()
    if marks[expected] & set(data):
        return expected
    return next((kind for kind, own in marks.items() if own & set(data)), expected)


def check_kind(data: dict, expected: str, path) -> None:
    """A file of another kind than the command takes: one line saying what it is and what the command needs."""
    found = kind_of(data, expected)
    if found != expected:
        has = ", ".join(f"{k}:" for k in sorted(_marks()[found] & set(data)))
        raise ScenarioError([f"{path}: this is {_a(found)} {found} file (it has {has}), not {_a(expected)} "
                             f"{expected} file: run it with `{FILE_KINDS[found][0]} {path}`; {_a(expected)} "
                             f"{expected} file has {FILE_KINDS[expected][1]}"])


def _a(kind: str) -> str:
    return "an" if kind[0] in "aeiou" else "a"


def not_a_run_folder(path, takes: str) -> str | None:
    """Why ``path`` is not a run folder (missing, a file, a folder without run.json), naming what it is, then
    ``takes`` (what the command takes); None for a folder with a run.json."""
    path = Path(path)
    if not path.exists():
        return f"{path}: not a run folder: there is no such folder; {takes}"
    if path.is_dir() and (path / "run.json").is_file():
        return None
    what = what_is(path) or "a file"
    return f"{path}: this is {what}{' without run.json' if path.is_dir() else ''}, not a run folder; {takes}"


def what_is(path) -> str | None:
    """What a path given to a command that takes another kind is, as far as a look tells: a run or sweep
    folder, a scenario, sweep or map file; None if it cannot tell."""
    path = Path(path)
    if path.is_dir():
        return ("a run folder" if (path / "run.json").is_file() else
                "a sweep or map folder" if (path / "criteria.csv").is_file() else "a folder")
    try:
        data = read_file(path)
    except ScenarioError:
        return None
    found = kind_of(data, "scenario")
    return f"{_a(found)} {found} file" if _marks()[found] & set(data) else None


def read_file(path: Path, kind: str = "scenario") -> dict:
    """One YAML file of that kind (scenario, sweep, map) as a mapping (no ``extends`` resolved). Its top-level keys
    starting with ``x-`` hold anchors for merge keys (``x-defaults: &d {...}`` then ``benchmark: {<<: *d, case:
    4}``) and are dropped."""
    data = parse(read_text(path, f"{kind} file", MAX_FILE_BYTES), str(path))
    if not isinstance(data, dict):
        raise ScenarioError([f"{path}: {_a(kind)} {kind} file is a mapping of keys: {FILE_KINDS[kind][1]}"])
    return {k: v for k, v in data.items() if not (isinstance(k, str) and k.startswith(ANCHORS_PREFIX))}


def read_yaml(path: Path, _chain: tuple = (), kind: str = "scenario") -> dict:
    """A scenario file (or a sweep or map file: ``kind``, which it must be); ``extends: other.yaml`` starts from
    that file (deep-merged, this file wins), so scenarios that differ in a few keys share the rest. Paths in a
    file are relative to that file."""
    path = Path(path)
    data = upgrade(read_file(path, kind), str(path))
    check_kind(data, kind, path)
    if "extends" not in data:
        return data
    extends = data.pop("extends")
    if not isinstance(extends, str):
        raise ScenarioError([f"{path}: extends: expected the path of a scenario file, got {extends!r}"])
    base_path = (path.parent / extends).resolve()
    if base_path in _chain:
        raise ScenarioError([f"{path}: extends: {base_path} extends itself (through {', '.join(map(str, _chain))})"])
    if not base_path.is_file():
        raise ScenarioError([f"{path}: extends: file not found: {base_path}"])
    base = read_yaml(base_path, _chain + (path.resolve(),), kind)
    for section, key in (("fmus", "fmu"), ("excitations", "file")):
        entries = base.get(section)
        for entry in (entries.values() if isinstance(entries, dict) else ()):
            if isinstance(entry, dict) and isinstance(entry.get(key), str):
                entry[key] = str((base_path.parent / entry[key]).resolve())
    return merge(base, data)
