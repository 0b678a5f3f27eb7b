"""Limits on an FMU read from a file we did not build (a member of an .ssp, an FMU beside an
.ssd): checked on its zip directory and its modelDescription.xml in streaming, before fmpy
unpacks it or parses the description into memory.

Why: fmpy builds a Python object per declared variable (about 2.2 kB each, measured: an FMU of
a million variables, 6 MB zipped, took 2.2 GB of RSS in ``auvnav run``), and unpacks every
member as it comes. The limits (keys of :data:`auvnav.cosim.ssp.LIMITS`) are the archive's own
(``members``, ``total_bytes``, ``ratio`` above ``ratio_above``) applied to the FMU's members, plus
``fmu_description_bytes`` (the size of modelDescription.xml) and ``fmu_variables`` (the elements
of its ModelVariables, FMI 2 ScalarVariable or FMI 3 Float64, Int32, ...). Our FMUs have 5-98
variables and descriptions of 3-32 kB.
"""

from __future__ import annotations

import zipfile

from lxml import etree

__all__ = ["fmu_problem"]



def _where(key: str) -> str:
    return f"(auvnav.cosim.ssp.LIMITS[{key!r}])"


class _Capped:
    """A binary stream that fails past ``limit`` bytes, whatever the zip directory declared."""

    def __init__(self, raw, limit: int):
        self.raw, self.left = raw, limit + 1

    def read(self, n: int = -1) -> bytes:
        n = self.left if n is None or n < 0 else min(n, self.left)
        data = self.raw.read(n)
        self.left -= len(data)
        if self.left <= 0:
            raise _TooLarge
        return data


class _TooLarge(Exception):
    pass


def _variables(stream, most: int) -> int:
    """The number of children of ModelVariables, counted in streaming (elements freed as they
    end); stops counting past ``most``."""
    n = 0
    depth = 0
    in_variables = False
    for event, el in etree.iterparse(stream, events=("start", "end"), resolve_entities=False, no_network=True,
                                     load_dtd=False, huge_tree=False, remove_comments=True):
        if event == "start":
            depth += 1
            if depth == 2 and etree.QName(el).localname == "ModelVariables":
                in_variables = True
            elif depth == 3 and in_variables:
                n += 1
                if n > most:
                    return n
            continue
        depth -= 1
        if depth == 1:
            in_variables = False
        if depth >= 2:
            el.clear()
            while el.getprevious() is not None:
                del el.getparent()[0]
    return n


def fmu_problem(source, limits: dict) -> str | None:
    """What makes the FMU ``source`` (a path or a seekable binary file) exceed ``limits``, as a
    message naming the member and the limit; None when it is within them. An FMU that is not a
    zip archive, or has no modelDescription.xml, is left to the reader that reports it."""
    try:
        with zipfile.ZipFile(source) as zf:
            infos = [i for i in zf.infolist() if not i.is_dir()]
            if len(infos) > limits["members"]:
                return f"{len(infos)} members, more than the limit of {limits['members']} {_where('members')}"
            total = 0
            for i in infos:
                if i.file_size > limits["ratio_above"] and i.file_size > limits["ratio"] * max(i.compress_size, 1):
                    return (f"member {i.filename!r} is compressed {i.file_size / max(i.compress_size, 1):.0f}:1 "
                            f"({i.file_size} bytes in {i.compress_size}), more than the limit of "
                            f"{limits['ratio']}:1 for members over {limits['ratio_above']} bytes {_where('ratio')}")
                total += i.file_size
            if total > limits["total_bytes"]:
                return f"{total} bytes uncompressed, more than the limit of {limits['total_bytes']} bytes {_where('total_bytes')}"
            try:
                md = zf.getinfo("modelDescription.xml")
            except KeyError:
                return None
            most = limits["fmu_description_bytes"]
            if md.file_size > most:
                return (f"modelDescription.xml is {md.file_size} bytes, more than the limit of {most} bytes "
                        f"for an FMU's model description {_where('fmu_description_bytes')}")
            with zf.open(md) as raw:
                try:
                    n = _variables(_Capped(raw, most), limits["fmu_variables"])
                except _TooLarge:
                    return (f"modelDescription.xml holds more than the limit of {most} bytes for an FMU's "
                            f"model description {_where('fmu_description_bytes')}")
                except etree.XMLSyntaxError:
                    return None                 # the reader reports the malformed XML with its line
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError):
        return None
    if n > limits["fmu_variables"]:
        return (f"modelDescription.xml declares more than the limit of {limits['fmu_variables']} variables "
                f"{_where('fmu_variables')}")
    return None
