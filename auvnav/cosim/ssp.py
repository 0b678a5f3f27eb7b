"""SSP 1.0 system descriptions: XSD validation, reading, FMU resolution, packing, ordering.

A *system* is a folder holding ``SystemStructure.ssd`` (plus its ``.ssv`` parameter sets), the
``.ssd`` file itself, or a packed ``.ssp`` archive (a zip with ``SystemStructure.ssd`` at its root
and the FMUs under ``resources/``).  Only flat systems are supported: every element is a component
with a ``source``, and every connection joins two components.

Every problem is reported as :class:`SspError`, whose message names the file (and line where
known), the element or connector, and what was expected.
"""

from __future__ import annotations

import errno
import functools
import io
import heapq
import os
import posixpath
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

from lxml import etree

from .archive import write_zip
from .fmulimits import fmu_problem

__all__ = [
    "SspError", "Connector", "Geometry", "Component", "Connection", "System",
    "validate", "read_system", "resolve_fmu", "pack_system", "topological_order",
    "SSD_NAME", "NS", "system_file",
]

SSD_NAME = "SystemStructure.ssd"

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
_PREFIX_OF = {uri: prefix for prefix, uri in NS.items()}

# root element (namespace, local name) -> schema file shipped with fmpy
_SCHEMAS = {
    (NS["ssd"], "SystemStructureDescription"): "SystemStructureDescription.xsd",
    (NS["ssv"], "ParameterSet"): "SystemStructureParameterValues.xsd",
    (NS["ssm"], "ParameterMapping"): "SystemStructureParameterMapping.xsd",
}

_TYPES = ("Real", "Integer", "Boolean", "String")
_OSP_ANNOTATION = "com.opensimulationplatform"


class SspError(Exception):
    """An SSP file is missing, malformed, schema-invalid or inconsistent.

    ``file`` and ``line`` hold the location when known; the message always contains them.
    """

    def __init__(self, message: str, file: str | None = None, line: int | None = None):
        super().__init__(message)
        self.file = file
        self.line = line


def _error(label: str, line: int | None, message: str) -> SspError:
    where = f"{label}:{line}" if line else label
    return SspError(f"{where}: {message}", file=label, line=line)


# --------------------------------------------------------------------------- data classes


@dataclass(frozen=True)
class Connector:
    """A component connector: kind is input/output/parameter/calculatedParameter/inout."""

    name: str
    kind: str
    type: str  # 'Real' | 'Integer' | 'Boolean' | 'String'
    unit: str | None = None


@dataclass(frozen=True)
class Geometry:
    """``ssd:ElementGeometry``: lower-left (x1, y1) and upper-right (x2, y2) corners."""

    x1: float
    y1: float
    x2: float
    y2: float


@dataclass
class Component:
    """One ``ssd:Component``; ``source`` is the attribute as written (e.g. resources/Vehicle.fmu)."""

    name: str
    source: str
    connectors: dict[str, Connector] = field(default_factory=dict)
    geometry: Geometry | None = None


@dataclass(frozen=True)
class Connection:
    """A connection from an output (start) to an input (end)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return (f"{self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


@dataclass
class System:
    """A flat SSP system as read by :func:`read_system`.

    ``parameters``: component -> variable -> (type, value); ``default_experiment``:
    (start_time, stop_time or None, step_size or None).
    """

    name: str
    source: Path
    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    parameters: dict[str, dict[str, tuple[str, object]]] = field(default_factory=dict)
    default_experiment: tuple[float, float | None, float | None] = (0.0, None, None)
    # where the SSD's relative URIs resolve: the folder, or the .ssp archive
    #: (type, ssc:Annotation element, file label) of the annotations of the SSD's root, System and
    #: DefaultExperiment (auvnav.cosim.checks reads type org.auvnav.checks)
    annotations: list = field(default_factory=list, repr=False, compare=False)
    _base: Path = field(default=None, repr=False, compare=False)
    _archive: Path | None = field(default=None, repr=False, compare=False)
    _extracted: Path | None = field(default=None, repr=False, compare=False)


# --------------------------------------------------------------------------- XML + XSD


@functools.lru_cache(maxsize=None)
def _schema(filename: str) -> etree.XMLSchema:
    import fmpy.ssp

    path = os.path.join(os.path.dirname(fmpy.ssp.__file__), "schema", filename)
    return etree.XMLSchema(etree.parse(path))


def _short(message: str) -> str:
    """Replace '{namespace-uri}' in lxml messages by the usual 'ssd:' style prefix."""
    for uri, prefix in _PREFIX_OF.items():
        message = message.replace("{%s}" % uri, prefix + ":")
    return message


def _parse(data: bytes, label: str) -> etree._ElementTree:
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    try:
        return etree.ElementTree(etree.fromstring(data, parser))
    except etree.XMLSyntaxError as e:
        # the parser's own log: the exception's is lxml's per-thread log, whose first entry can be
        # an earlier document's error
        log = parser.error_log
        entry = log[0] if len(log) else None
        line = entry.line if entry is not None else e.lineno
        msg = entry.message if entry is not None else str(e)
        raise _error(label, line, f"not well-formed XML: {msg}") from None
    except ValueError as e:  # e.g. unicode string with an encoding declaration
        raise _error(label, None, f"not well-formed XML: {e}") from None


def _check_schema(element, schema_file: str, label: str) -> None:
    schema = _schema(schema_file)
    if schema.validate(element):
        return
    errors = list(schema.error_log)
    first = errors[0]
    more = f" (and {len(errors) - 1} more schema error{'s' if len(errors) > 2 else ''})" \
        if len(errors) > 1 else ""
    raise _error(label, first.line,
                 f"does not conform to the SSP 1.0 schema {schema_file}: "
                 f"{_short(first.message)}{more}")


def _schema_for(root, label: str) -> str:
    qn = etree.QName(root)
    try:
        return _SCHEMAS[(qn.namespace, qn.localname)]
    except KeyError:
        raise _error(label, root.sourceline,
                     f"root element '{_short(root.tag)}' is not an SSP 1.0 "
                     "ssd:SystemStructureDescription, ssv:ParameterSet or ssm:ParameterMapping") from None


def _load(data: bytes, label: str, expect: str | None = None) -> etree._ElementTree:
    """Parse and XSD-validate one SSP XML document; ``expect`` is the required schema file."""
    tree = _parse(data, label)
    root = tree.getroot()
    schema_file = _schema_for(root, label)
    if expect is not None and schema_file != expect:
        wanted = {v: f"{_PREFIX_OF[k[0]]}:{k[1]}" for k, v in _SCHEMAS.items()}[expect]
        raise _error(label, root.sourceline,
                     f"expected an {wanted} document, found root element '{_short(root.tag)}'")
    _check_schema(tree, schema_file, label)
    return tree


def validate(path) -> None:
    """XSD-validate one .ssd, .ssv (or .ssm) file against fmpy's SSP 1.0 schemas."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise _error(str(path), None, f"cannot read file: {e.strerror or e}") from None
    _load(data, str(path))


# --------------------------------------------------------------------------- sources


class _Folder:
    """Reads files relative to a system folder."""

    def __init__(self, base: Path):
        self.base = base

    def label(self, rel: str) -> str:
        return str(self.base / rel)

    def read(self, rel: str) -> bytes | None:
        p = self.base / rel
        return p.read_bytes() if p.is_file() else None


#: Limits on a packed .ssp, checked on the archive's directory before anything is unpacked (and
#: the sizes again while members are read, in streaming): the number of members, their total
#: uncompressed size, the compression ratio of any member larger than ``ratio_above`` bytes, and
#: the size of an XML document (SSD, SSV) read into memory. Generous for real systems (ours: 12
#: members, 3 MB, FMUs stored, XML at 5-10:1); a zip bomb is at 1000:1.
#: The same limits apply to the members of each FMU in it, with ``fmu_description_bytes`` and
#: ``fmu_variables`` on its modelDescription.xml (:mod:`auvnav.cosim.fmulimits`; also checked on an
#: FMU beside an .ssd before the master unpacks it).
LIMITS = {"members": 10_000, "total_bytes": 2 << 30, "ratio": 100, "ratio_above": 1 << 20,
          "xml_bytes": 64 << 20, "fmu_description_bytes": 16 << 20, "fmu_variables": 50_000}
_CHUNK = 1 << 20


def _inside(name: str) -> str | None:
    """A member or source path normalized inside the archive, None if it points outside."""
    norm = posixpath.normpath(name.replace("\\", "/"))
    if posixpath.isabs(norm) or norm == ".." or norm.startswith("../") or (len(norm) > 1 and norm[1] == ":"):
        return None
    return norm


class _WriteError(Exception):
    """An OSError of the destination while a member is copied (not the archive's)."""

    def __init__(self, error: OSError):
        super().__init__(str(error))
        self.error = error


class _Archive:
    """Reads files from inside a .ssp zip archive, within :data:`LIMITS`."""

    def __init__(self, path: Path):
        self.path = path
        try:
            with zipfile.ZipFile(path) as zf:
                infos = [i for i in zf.infolist() if not i.is_dir()]
        except (zipfile.BadZipFile, OSError, ValueError) as e:
            raise _error(str(path), None, f"not a readable .ssp (zip) archive: {e}") from None
        label = str(path)
        if len(infos) > LIMITS["members"]:
            raise _error(label, None, f"{len(infos)} members, more than the limit of {LIMITS['members']} "
                         "(auvnav.cosim.ssp.LIMITS)")
        total = 0
        self.entries: dict[str, zipfile.ZipInfo] = {}
        for i in infos:
            norm = _inside(i.filename)
            if norm is None:
                raise _error(label, None, f"member {i.filename!r} points outside the archive")
            if i.file_size > LIMITS["ratio_above"] and i.file_size > LIMITS["ratio"] * max(i.compress_size, 1):
                raise _error(label, None, f"member {i.filename!r} is compressed "
                             f"{i.file_size / max(i.compress_size, 1):.0f}:1 ({i.file_size} bytes in "
                             f"{i.compress_size}), more than the limit of {LIMITS['ratio']}:1 for members over "
                             f"{LIMITS['ratio_above']} bytes (auvnav.cosim.ssp.LIMITS)")
            total += i.file_size
            self.entries[norm] = i
        if total > LIMITS["total_bytes"]:
            raise _error(label, None, f"{total} bytes uncompressed, more than the limit of {LIMITS['total_bytes']} "
                         "bytes (auvnav.cosim.ssp.LIMITS)")
        self._check_fmus()

    def _check_fmus(self) -> None:
        """Each member FMU within LIMITS (:func:`auvnav.cosim.fmulimits.fmu_problem`), read in place."""
        fmus = [(n, i) for n, i in self.entries.items() if n.lower().endswith(".fmu")]
        if not fmus:
            return
        try:
            with zipfile.ZipFile(self.path) as zf:
                for norm, info in fmus:
                    with zf.open(info) as member:
                        problem = fmu_problem(member, LIMITS)
                    if problem:
                        raise _error(self.label(norm), None, f"member FMU: {problem}")
        except (zipfile.BadZipFile, OSError, ValueError) as e:
            raise _error(str(self.path), None, f"not a readable .ssp (zip) archive: {e}") from None

    def label(self, rel: str) -> str:
        return f"{self.path}!/{rel}"

    def read(self, rel: str) -> bytes | None:
        """An XML member's bytes (at most LIMITS["xml_bytes"]), None if there is none."""
        info = self.entries.get(posixpath.normpath(rel))
        if info is None:
            return None
        limit = LIMITS["xml_bytes"]
        if info.file_size > limit:
            raise _error(self.label(rel), None, f"{info.file_size} bytes, more than the limit of {limit} bytes "
                         "for an XML document (auvnav.cosim.ssp.LIMITS)")
        out = io.BytesIO()
        self.copy(info, out, limit)
        return out.getvalue()

    def copy(self, info: zipfile.ZipInfo, dst, limit: int) -> int:
        """Stream one member into the file object ``dst`` in chunks; SspError when it is corrupt
        or yields more than its declared size or ``limit``. The bytes copied."""
        n = 0
        try:
            with zipfile.ZipFile(self.path) as zf, zf.open(info) as src:
                while True:
                    chunk = src.read(_CHUNK)
                    if not chunk:
                        break
                    n += len(chunk)
                    if n > min(info.file_size, limit):
                        raise _error(self.label(info.filename), None, "holds more than its declared size")
                    try:
                        dst.write(chunk)
                    except OSError as e:
                        raise _WriteError(e) from None
        except _WriteError as e:
            raise e.error from None
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as e:
            raise _error(self.label(info.filename), None, f"cannot extract it: {e}") from None
        return n


def _uri_path(uri: str) -> str | None:
    """A relative (or file:) URI as a relative/absolute path string; None if unsupported."""
    parts = urlsplit(uri)
    if parts.scheme in ("", "file") and not parts.fragment and not parts.query:
        if parts.scheme == "file":
            return unquote(parts.path)
        return unquote(uri)
    return None


# --------------------------------------------------------------------------- reading


def _q(prefix: str, local: str) -> str:
    return "{%s}%s" % (NS[prefix], local)


def _kind_phrase(c: Connector) -> str:
    """A phrase like "'x' is an input" for messages."""
    return f"{c.name!r} is {'an' if c.kind[0] in 'aeiou' else 'a'} {c.kind}"


def _float(value: str, label: str, line: int | None, what: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise _error(label, line, f"{what}: expected a number, got {value!r}") from None


def _units(parent, container: str, label: str) -> set[str]:
    return {u.get("name") for u in parent.findall(f"{container}:Units/ssc:Unit", NS)}


def _parameter_set(pset, label: str, prefix: str, where: str) -> dict[str, tuple[str, object]]:
    """Values of one (already validated) ssv:ParameterSet element, names with ``prefix`` prepended."""
    units = _units(pset, "ssv", label)
    values: dict[str, tuple[str, object]] = {}
    for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        typed = next(iter(c for c in p if etree.QName(c).namespace == NS["ssv"]), None)
        kind = etree.QName(typed).localname if typed is not None else None
        if kind not in _TYPES:
            raise _error(label, p.sourceline,
                         f"{where}: parameter {name!r} has type {kind}; "
                         f"supported types are {', '.join(_TYPES)}")
        raw = typed.get("value")
        if kind == "Real":
            value: object = float(raw)
            unit = typed.get("unit")
            if unit is not None and unit not in units:
                raise _error(label, typed.sourceline,
                             f"{where}: parameter {name!r} uses unit {unit!r}, which this file's "
                             f"ssv:Units does not define (defined: {sorted(units) or 'none'})")
        elif kind == "Integer":
            value = int(raw)
        elif kind == "Boolean":
            value = raw.strip() in ("true", "1")
        else:
            value = raw
        full = prefix + name
        if full in values:
            raise _error(label, p.sourceline, f"{where}: parameter {full!r} is defined twice")
        values[full] = (kind, value)
    return values


def _binding_values(binding, src, ssd_label: str, where: str) -> dict[str, tuple[str, object]]:
    """Parameter values of one ssd:ParameterBinding (an .ssv file or inline values)."""
    line = binding.sourceline
    btype = binding.get("type", "application/x-ssp-parameter-set")
    if btype != "application/x-ssp-parameter-set":
        raise _error(ssd_label, line, f"{where}: ParameterBinding type {btype!r} is not supported "
                     "(expected application/x-ssp-parameter-set)")
    if binding.get("sourceBase", "SSD") != "SSD":
        raise _error(ssd_label, line, f"{where}: ParameterBinding sourceBase="
                     f"{binding.get('sourceBase')!r} is not supported (expected 'SSD')")
    if binding.find("ssd:ParameterMapping", NS) is not None:
        raise _error(ssd_label, line, f"{where}: ParameterBinding with a ParameterMapping "
                     "is not supported")
    prefix = binding.get("prefix", "")
    source = binding.get("source")
    if source is not None:
        rel = _uri_path(source)
        if rel is None:
            raise _error(ssd_label, line, f"{where}: ParameterBinding source {source!r} is not "
                         "a relative path (only files next to the SSD are supported)")
        data = src.read(rel)
        if data is None:
            raise _error(ssd_label, line, f"{where}: parameter file {source!r} not found "
                         f"(looked for {src.label(rel)})")
        label = src.label(rel)
        tree = _load(data, label, expect="SystemStructureParameterValues.xsd")
        return _parameter_set(tree.getroot(), label, prefix, where)
    values_el = binding.find("ssd:ParameterValues", NS)
    if values_el is None:
        raise _error(ssd_label, line, f"{where}: ParameterBinding has neither a source "
                     "attribute nor ssd:ParameterValues")
    sets = values_el.findall("ssv:ParameterSet", NS)
    if len(sets) != 1 or len(values_el) != 1:
        raise _error(ssd_label, values_el.sourceline, f"{where}: ssd:ParameterValues must hold "
                     "exactly one ssv:ParameterSet")
    # the SSD schema only checks inline content laxly: validate it against the SSV schema here
    _check_schema(sets[0], "SystemStructureParameterValues.xsd", ssd_label)
    return _parameter_set(sets[0], ssd_label, prefix, where)


def _open(path: Path):
    """(source reader, ssd label, ssd bytes, base folder, archive) for a folder/.ssd/.ssp path."""
    if path.is_dir():
        ssd = path / SSD_NAME
        if not ssd.is_file():
            raise _error(str(path), None, f"no {SSD_NAME} in this folder (expected a system "
                         "folder, an .ssd file or an .ssp archive)")
        return _Folder(path), str(ssd), ssd.read_bytes(), path, None
    if not path.exists():
        raise _error(str(path), None, "no such file or folder (expected a system folder, "
                     "an .ssd file or an .ssp archive)")
    if path.suffix.lower() == ".ssp" or (path.suffix.lower() != ".ssd" and zipfile.is_zipfile(path)):
        arc = _Archive(path)
        data = arc.read(SSD_NAME)
        if data is None:
            raise _error(str(path), None, f"archive has no {SSD_NAME} at its root "
                         f"(entries: {', '.join(sorted(arc.entries)) or 'none'})")
        return arc, arc.label(SSD_NAME), data, path.parent, path
    return _Folder(path.parent), str(path), path.read_bytes(), path.parent, None


def system_file(path, rel: str) -> bytes | None:
    """The bytes of the file ``rel`` of a system (its folder, beside its .ssd, or inside its .ssp
    within :data:`LIMITS`), e.g. its readme; None when there is none."""
    return _open(Path(path))[0].read(rel)


def read_system(path) -> System:
    """Read and check a flat SSP system (folder, .ssd file or .ssp archive)."""
    path = Path(path)
    try:
        return _read_system(path)
    except SspError:
        raise
    except (etree.LxmlError, KeyError, ValueError, TypeError, OSError, zipfile.BadZipFile) as e:
        raise _error(str(path), None, f"cannot read SSP system: {type(e).__name__}: {e}") from e


def _read_system(path: Path) -> System:
    src, label, data, base, archive = _open(path)
    root = _load(data, label, expect="SystemStructureDescription.xsd").getroot()
    sys_el = root.find("ssd:System", NS)
    system = System(name=root.get("name"), source=path, _base=base, _archive=archive)
    units = _units(root, "ssd", label)

    # components
    elements = sys_el.find("ssd:Elements", NS)
    for el in (elements if elements is not None else []):
        if not isinstance(el.tag, str):
            continue  # comments, processing instructions
        kind = etree.QName(el).localname
        name = el.get("name")
        if kind != "Component":
            raise _error(label, el.sourceline, f"element {name!r} is an ssd:{kind}; only flat "
                         "systems of ssd:Component elements are supported (no nested ssd:System "
                         "or SignalDictionaryReference)")
        if name in system.components:
            raise _error(label, el.sourceline, f"component name {name!r} is used twice")
        ctype = el.get("type", "application/x-fmu-sharedlibrary")
        if ctype != "application/x-fmu-sharedlibrary":
            raise _error(label, el.sourceline, f"component {name!r} has type {ctype!r}; expected "
                         "application/x-fmu-sharedlibrary (an FMU)")
        comp = Component(name=name, source=el.get("source"))
        if archive is not None:
            rel = _uri_path(comp.source or "")
            if rel is not None and _inside(rel) is None:
                raise _error(label, el.sourceline, f"component {name!r}: source {comp.source!r} points outside "
                             "the archive; a packed .ssp must hold its FMUs")
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            cname = c.get("name")
            typed = next(iter(t for t in c if etree.QName(t).namespace == NS["ssc"]), None)
            ctype = etree.QName(typed).localname if typed is not None else None
            if ctype not in _TYPES:
                raise _error(label, c.sourceline,
                             f"component {name!r}, connector {cname!r}: "
                             + ("has no type; expected one of " if ctype is None
                                else f"type ssc:{ctype} is not supported; expected one of ")
                             + ", ".join(f"ssc:{t}" for t in _TYPES))
            unit = typed.get("unit")
            if unit is not None and unit not in units:
                raise _error(label, typed.sourceline,
                             f"component {name!r}, connector {cname!r}: unit {unit!r} is not "
                             f"defined in ssd:Units (defined: {sorted(units) or 'none'})")
            if cname in comp.connectors:
                raise _error(label, c.sourceline,
                             f"component {name!r}: connector {cname!r} is declared twice")
            comp.connectors[cname] = Connector(cname, c.get("kind"), ctype, unit)
        g = el.find("ssd:ElementGeometry", NS)
        if g is not None:
            comp.geometry = Geometry(*(float(g.get(k)) for k in ("x1", "y1", "x2", "y2")))
        system.components[name] = comp
        params = system.parameters.setdefault(name, {})
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            params.update(_binding_values(b, src, label, f"component {name!r}"))

    # system-level bindings: names are 'component.variable'; they override component bindings
    for b in sys_el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for full, value in _binding_values(b, src, label, f"system {sys_el.get('name')!r}").items():
            owner = max((c for c in system.components if full.startswith(c + ".")),
                        key=len, default=None)
            if owner is None:
                raise _error(label, b.sourceline,
                             f"system-level parameter {full!r}: expected 'component.variable' "
                             f"with a known component (components: {', '.join(system.components)})")
            system.parameters[owner][full[len(owner) + 1:]] = value

    if sys_el.find("ssd:Connectors/ssd:Connector", NS) is not None:
        raise _error(label, sys_el.sourceline, f"system {sys_el.get('name')!r} declares its own "
                     "connectors; only flat systems (connections between components) are supported")

    # connections
    fed_by: dict[tuple[str, str], tuple[Connection, int]] = {}
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        line = c.sourceline
        what = f"connection {c.get('startElement')}.{c.get('startConnector')} -> " \
               f"{c.get('endElement')}.{c.get('endConnector')}"
        ends = {}
        for side in ("start", "end"):
            elem, conn = c.get(side + "Element"), c.get(side + "Connector")
            if elem is None:
                raise _error(label, line, f"{what}: {side}Element is missing; only connections "
                             "between components are supported (flat systems)")
            comp = system.components.get(elem)
            if comp is None:
                raise _error(label, line, f"{what}: {side}Element {elem!r} is not a component "
                             f"of this system (components: {', '.join(system.components) or 'none'})")
            connector = comp.connectors.get(conn)
            if connector is None:
                raise _error(label, line, f"{what}: component {elem!r} has no connector {conn!r} "
                             f"(its connectors: {', '.join(comp.connectors) or 'none'})")
            ends[side] = connector
        if ends["start"].kind not in ("output", "calculatedParameter", "inout"):
            raise _error(label, line, f"{what}: start connector {_kind_phrase(ends['start'])}; "
                         "expected an output (or calculatedParameter/inout)")
        if ends["end"].kind not in ("input", "parameter", "inout"):
            raise _error(label, line, f"{what}: end connector {_kind_phrase(ends['end'])}; "
                         "expected an input (or parameter/inout)")
        if ends["start"].type != ends["end"].type:
            raise _error(label, line, f"{what}: connects a {ends['start'].type} to a "
                         f"{ends['end'].type}; expected matching types")
        conn = Connection(c.get("startElement"), c.get("startConnector"),
                          c.get("endElement"), c.get("endConnector"))
        key = (conn.end_element, conn.end_connector)
        if key in fed_by:
            other, other_line = fed_by[key]
            raise _error(label, line, f"input {key[0]}.{key[1]} is fed by two connections: "
                         f"{other} (line {other_line}) and {conn}; expected at most one")
        fed_by[key] = (conn, line)
        system.connections.append(conn)

    for parent in (root, sys_el, root.find("ssd:DefaultExperiment", NS)):
        if parent is not None:
            system.annotations += [(a.get("type"), a, label)
                                   for a in parent.findall("ssd:Annotations/ssc:Annotation", NS)]

    # default experiment, step size from the OSP annotation
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        start = _float(exp.get("startTime", "0"), label, exp.sourceline, "DefaultExperiment startTime")
        stop = exp.get("stopTime")
        stop = _float(stop, label, exp.sourceline, "DefaultExperiment stopTime") if stop else None
        step = None
        for a in exp.findall("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") != _OSP_ANNOTATION:
                continue
            for f in a.findall("osp:Algorithm/osp:FixedStepAlgorithm", NS):
                what = "osp:FixedStepAlgorithm baseStepSize"
                if f.get("baseStepSize") is None:
                    raise _error(label, f.sourceline, f"{what} is missing")
                step = _float(f.get("baseStepSize"), label, f.sourceline, what)
                if not step > 0:
                    raise _error(label, f.sourceline, f"{what} must be > 0, got {step}")
        system.default_experiment = (start, stop, step)
    return system


# --------------------------------------------------------------------------- FMUs


def _extract(system: System) -> Path:
    """Unpack a packed system once (into a temporary folder removed with the System), member by
    member in streaming, within :data:`LIMITS` (checked again on the bytes as they come)."""
    if system._extracted is None:
        arc = _Archive(system._archive)
        tmp = Path(tempfile.mkdtemp(prefix=f"auvnav-ssp-{system.name}-"))
        weakref.finalize(system, shutil.rmtree, tmp, True)
        try:
            left = LIMITS["total_bytes"]
            for norm, info in arc.entries.items():
                target = tmp / norm
                try:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    with open(target, "wb") as f:
                        left -= arc.copy(info, f, left)
                except OSError as e:
                    if e.errno in (errno.ENOSPC, errno.EDQUOT):
                        raise _error(str(system._archive), None, f"no space left in the temporary folder {tmp.parent} "
                                     f"to unpack {info.filename!r}: free some there, or set TMPDIR to a folder "
                                     "with room") from None
                    raise _error(str(system._archive), None, f"cannot unpack {info.filename!r} into the temporary "
                                 f"folder {tmp.parent}: {e.strerror or e}") from None
        except BaseException:
            shutil.rmtree(tmp, True)            # nothing half-unpacked is left behind
            raise
        system._extracted = tmp
    return system._extracted


def resolve_fmu(system: System, component_name: str, search_dirs=()) -> Path:
    """The FMU file of a component: next to the SSD (or inside the .ssp), else in search_dirs."""
    comp = system.components.get(component_name)
    if comp is None:
        raise _error(str(system.source), None, f"no component {component_name!r} "
                     f"(components: {', '.join(system.components)})")
    rel = _uri_path(comp.source)
    if rel is None:
        raise _error(str(system.source), None, f"component {component_name!r}: source "
                     f"{comp.source!r} is not a relative path or file: URI")
    tried: list[Path] = []
    if system._archive is not None:        # only the archive's own FMUs
        inside = _inside(rel)
        if inside is None:
            raise _error(str(system.source), None, f"component {component_name!r}: source {comp.source!r} "
                         "points outside the archive; a packed .ssp must hold its FMUs")
        tried.append(_extract(system) / inside)
    else:
        tried.append(system._base / rel)
        # "resources/<Model>.fmu" is looked up by file name in each folder; a source in a sub-folder,
        # "resources/native/<Model>.fmu", in that sub-folder of each (the native FMUs of a build)
        tail = rel[len("resources/"):] if rel.startswith("resources/") else ""
        tried += [Path(d) / (tail if "/" in tail else posixpath.basename(rel)) for d in search_dirs]
    for p in tried:
        if p.is_file():
            return p
    raise _error(str(system.source), None,
                 f"component {component_name!r}: FMU for source {comp.source!r} not found; tried "
                 + ", ".join(str(p) for p in tried)
                 + ". Build the FMUs with `auvnav build` (or pass the folder holding them).")


def _arcname(rel: str, what: str, label: str) -> str:
    name = posixpath.normpath(rel.replace("\\", "/"))
    if name.startswith("../") or name == ".." or posixpath.isabs(name):
        raise _error(label, None, f"{what}: path {rel!r} points outside the archive")
    return name


def pack_system(folder, fmu_dirs, out_path) -> Path:
    """Write a deterministic .ssp archive of a system folder and its components' FMUs."""
    folder = Path(folder)
    if folder.is_file():
        folder = folder.parent
    system = read_system(folder)
    if isinstance(fmu_dirs, (str, os.PathLike)):
        fmu_dirs = [fmu_dirs]
    files: dict[str, Path] = {SSD_NAME: folder / SSD_NAME}
    for p in sorted(folder.iterdir()):
        if p.is_file() and (p.suffix.lower() in (".ssv", ".ssm") or p.name.lower().startswith("readme")):
            files[p.name] = p
    # parameter files referenced from sub-folders
    root = etree.parse(str(folder / SSD_NAME)).getroot()
    for b in root.iter(_q("ssd", "ParameterBinding"), _q("ssd", "ParameterMapping")):
        rel = _uri_path(b.get("source") or "")
        if rel:
            files[_arcname(rel, "parameter source", str(folder / SSD_NAME))] = folder / rel
    for name, comp in system.components.items():
        fmu = resolve_fmu(system, name, fmu_dirs)
        files[_arcname(_uri_path(comp.source), f"component {name!r} source", str(folder))] = fmu
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_zip(out_path, files)
    return out_path


# --------------------------------------------------------------------------- ordering


def topological_order(system: System) -> list[str]:
    """Components upstream first (Kahn); ties and cycles resolved by document order."""
    names = list(system.components)
    index = {n: i for i, n in enumerate(names)}
    edges = {(c.start_element, c.end_element) for c in system.connections
             if c.start_element != c.end_element}
    succ: dict[str, set[str]] = {n: set() for n in names}
    indeg = dict.fromkeys(names, 0)
    for a, b in edges:
        succ[a].add(b)
        indeg[b] += 1
    ready = [index[n] for n in names if indeg[n] == 0]
    heapq.heapify(ready)
    order: list[str] = []
    done: set[str] = set()
    while len(order) < len(names):
        if not ready:  # a cycle: take the earliest remaining component in document order
            heapq.heappush(ready, min(index[n] for n in names if n not in done))
        n = names[heapq.heappop(ready)]
        if n in done:
            continue
        done.add(n)
        order.append(n)
        for m in succ[n]:
            if m not in done:
                indeg[m] -= 1
                if indeg[m] == 0:
                    heapq.heappush(ready, index[m])
    return order
