#!/usr/bin/python3
"""Reads a VTK XML file with VTK's own readers and prints what it holds as one JSON object.

Used by tests/test_vtk_writer.cpp as an independent oracle for nlgeo's VTK writers: if VTK (and so
ParaView) reads a value back, the writer wrote it correctly.

Run with Debian's /usr/bin/python3 (python3-vtk9, python3-numpy); other Pythons may lack vtk.

Usage:
    /usr/bin/python3 tests/read_vtk.py FILE ARRAY_NAME [INDICES]

    FILE        a .vti (ImageData), .vtp (PolyData), .pvti / .pvtp (parallel header: its pieces
                are read as ONE ImageData / PolyData dataset, as ParaView shows it; piece file
                names relative to the header's directory) or .pvd (collection; every listed
                dataset, any of the above, is read, file names relative to the .pvd's
                directory).
    ARRAY_NAME  a point-data array that must exist in every dataset read.
    INDICES     optional comma-separated flat value indices (tuple * components + component);
                their values are reported under "at" as [index, value] pairs.

Output (one dataset):
    {"file", "type": "ImageData"|"PolyData" (also for .pvti / .pvtp), "number_of_points",
     ImageData: "dims", "origin", "spacing";
     PolyData:  "number_of_cells", "number_of_verts", "points", "verts_connectivity",
                "verts_offsets" (each a summary as below; offsets with VTK's leading 0);
     "array": {"name", "data_type" (VTK name: double/float/int/...), "components", "tuples",
               "values" (flat list, when at most SMALL_ARRAY values) or
               "count", "nan_count", "min", "max", "sum" (exactly rounded), "first" (20 values),
               and "at" when INDICES are given},
     "warnings": [VTK warning texts],
     .pvti / .pvtp only: "pieces": [each <Piece>'s Source as written]}
    A .pvd gives {"file", "type": "Collection", "datasets": [{"timestep", "dataset_file", ...}]}.
    The output is standard JSON: NaN and infinite values are the strings "NaN", "Infinity" and
    "-Infinity".

Besides VTK's own checks, raw appended data are checked to tile <AppendedData> exactly: VTK
silently reads a truncated raw file as zeros. For a parallel header every piece file must exist
and is checked the same way.

Exit status: 0 success; 1 VTK reported an error, the appended data are truncated or inconsistent,
or the file is missing or not understood;
2 the array is missing; 3 usage error. The reason goes to stderr.
"""

import json
import math
import os
import re
import struct
import sys
import xml.etree.ElementTree as ElementTree

from vtkmodules.util import numpy_support
from vtkmodules.util.misc import calldata_type
from vtkmodules.util.vtkConstants import VTK_STRING
from vtkmodules.vtkCommonCore import vtkCommand, vtkLogger, vtkOutputWindow, vtkStringOutputWindow
from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPImageDataReader, vtkXMLPolyDataReader, vtkXMLPPolyDataReader

SMALL_ARRAY = 4096
FIRST_COUNT = 20


class ReadFailure(Exception):
    def __init__(self, message, status=1):
        super().__init__(message)
        self.status = status


class MessageCollector:
    """Collects VTK errors and warnings from the reader's events and from the global window."""

    def __init__(self):
        # VTK also logs errors to stderr through loguru; they are collected here instead.
        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
        self.window = vtkStringOutputWindow()
        vtkOutputWindow.SetInstance(self.window)
        self.errors = []
        self.warnings = []

    def watch(self, vtk_object):
        vtk_object.AddObserver(vtkCommand.ErrorEvent, self._on_error)
        vtk_object.AddObserver(vtkCommand.WarningEvent, self._on_warning)

    def _on_error(self, _caller, _event, message=None):
        self.errors.append(str(message) if message is not None else "VTK error event")

    def _on_warning(self, _caller, _event, message=None):
        self.warnings.append(str(message) if message is not None else "VTK warning event")

    # Let VTK pass the message text as call data.
    _on_error = calldata_type(VTK_STRING)(_on_error)
    _on_warning = calldata_type(VTK_STRING)(_on_warning)

    def take_window_text(self):
        text = self.window.GetOutput() or ""
        # vtkStringOutputWindow accumulates; start each dataset afresh.
        self.window = vtkStringOutputWindow()
        vtkOutputWindow.SetInstance(self.window)
        return text


def summary(vtk_array, indices):
    """JSON-ready description of a vtkDataArray (flat values, component fastest)."""
    components = vtk_array.GetNumberOfComponents()
    tuples = vtk_array.GetNumberOfTuples()
    values = numpy_support.vtk_to_numpy(vtk_array).reshape(-1)
    result = {
        "name": vtk_array.GetName(),
        "data_type": vtk_array.GetDataTypeAsString(),
        "components": components,
        "tuples": tuples,
    }
    flat = values.tolist()  # exact: float32 -> Python float is lossless
    if len(flat) <= SMALL_ARRAY:
        result["values"] = flat
    else:
        finite = [v for v in flat if not (isinstance(v, float) and math.isnan(v))]
        result["count"] = len(flat)
        result["nan_count"] = len(flat) - len(finite)
        result["min"] = min(finite) if finite else None
        result["max"] = max(finite) if finite else None
        result["sum"] = math.fsum(finite)
        result["first"] = flat[:FIRST_COUNT]
    if indices:
        at = []
        for index in indices:
            if index < 0 or index >= len(flat):
                raise ReadFailure(f"index {index} is outside array '{result['name']}' of {len(flat)} values", 3)
            at.append([index, flat[index]])
        result["at"] = at
    return result


def check_appended_layout(path):
    """Checks that raw appended blocks tile the <AppendedData> section exactly.

    VTK's XML readers accept a file whose raw appended data are cut short (they read zeros and
    report nothing), so truncation is checked here, independently of VTK: every array's block
    (header_type byte count + payload) must lie inside the section, blocks must follow each other
    without gaps or overlaps, and the last one must end where </AppendedData> begins.
    """
    with open(path, "rb") as stream:
        content = stream.read()
    start_tag = content.find(b"<AppendedData")
    if start_tag < 0:
        return  # inline data only: nothing to check
    header = content[:start_tag].decode("utf-8", errors="replace")
    tag_end = content.find(b">", start_tag)
    if b'encoding="raw"' not in content[start_tag:tag_end] or "compressor=" in header:
        return  # base64 or compressed: VTK checks those itself
    underscore = content.find(b"_", tag_end)
    if underscore < 0:
        raise ReadFailure(f"{path}: <AppendedData> has no '_' marker")
    data_start = underscore + 1
    data_end = content.rfind(b"</AppendedData>")
    if data_end < data_start:
        raise ReadFailure(f"{path}: the file ends inside <AppendedData> (truncated?)")
    header_type = re.search(r'header_type="(\w+)"', header)
    header_format, header_size = ("<Q", 8) if header_type and header_type.group(1) == "UInt64" else ("<I", 4)
    # A set: VTK lets several arrays share one block.
    offsets = sorted({int(m.group(1)) for m in re.finditer(r'<DataArray[^>]*\boffset="(\d+)"', header)})
    position = 0
    for offset in offsets:
        if offset != position:
            raise ReadFailure(f"{path}: appended block at offset {offset}, expected {position} (gap or overlap)")
        if data_start + offset + header_size > data_end:
            raise ReadFailure(f"{path}: appended block at offset {offset} starts past the end of the data (truncated?)")
        (byte_count,) = struct.unpack_from(header_format, content, data_start + offset)
        position = offset + header_size + byte_count
        if data_start + position > data_end:
            raise ReadFailure(f"{path}: appended block at offset {offset} of {byte_count} bytes runs past the end of the data (truncated?)")
    trailing = content[data_start + position:data_end]
    if trailing.strip():
        raise ReadFailure(f"{path}: {len(trailing)} unexpected bytes after the last appended block")


READERS = {
    ".vti": ("ImageData", vtkXMLImageDataReader),
    ".vtp": ("PolyData", vtkXMLPolyDataReader),
    ".pvti": ("ImageData", vtkXMLPImageDataReader),
    ".pvtp": ("PolyData", vtkXMLPPolyDataReader),
}


def piece_sources(path):
    """Source attributes of a parallel header's <Piece> elements, each piece file checked."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise ReadFailure(f"{path}: not well-formed XML: {error}")
    directory = os.path.dirname(os.path.abspath(path))
    sources = []
    for element in root.iter("Piece"):
        source = element.get("Source")
        if not source:
            raise ReadFailure(f"{path}: a <Piece> has no Source attribute")
        piece_path = os.path.join(directory, source)
        if not os.path.isfile(piece_path):
            raise ReadFailure(f"{path}: piece file {piece_path} does not exist")
        check_appended_layout(piece_path)
        sources.append(source)
    return sources


def read_dataset(path, array_name, indices, collector):
    if not os.path.isfile(path):
        raise ReadFailure(f"{path}: no such file")
    extension = os.path.splitext(path)[1].lower()
    if extension not in READERS:
        raise ReadFailure(f"{path}: unknown extension '{extension}' (expected .vti, .vtp, .pvti, .pvtp or .pvd)", 3)
    data_type, reader_class = READERS[extension]
    parallel = extension.startswith(".p")
    sources = piece_sources(path) if parallel else None
    if not parallel:
        check_appended_layout(path)
    reader = reader_class()
    collector.watch(reader)
    reader.SetFileName(path)
    reader.Update()
    window_text = collector.take_window_text()
    errors = list(collector.errors)
    warnings = list(collector.warnings)
    collector.errors.clear()
    collector.warnings.clear()
    window_text = window_text.strip()
    if "ERROR" in window_text:
        errors.append(window_text)
    elif window_text:
        warnings.append(window_text)
    if reader.GetErrorCode() != 0:
        errors.append(f"reader error code {reader.GetErrorCode()}")
    if errors:
        raise ReadFailure(f"{path}: VTK reported errors:\n  " + "\n  ".join(errors))

    data = reader.GetOutput()
    if data is None:
        raise ReadFailure(f"{path}: the reader produced no output")
    result = {"file": path, "type": data_type, "number_of_points": data.GetNumberOfPoints()}
    if data_type == "ImageData":
        result["dims"] = list(data.GetDimensions())
        result["origin"] = list(data.GetOrigin())
        result["spacing"] = list(data.GetSpacing())
    else:
        result["number_of_cells"] = data.GetNumberOfCells()
        result["number_of_verts"] = data.GetNumberOfVerts()
        if data.GetPoints() is not None and data.GetNumberOfPoints() > 0:
            result["points"] = summary(data.GetPoints().GetData(), [])
        else:
            result["points"] = {"components": 3, "tuples": 0, "values": []}
        verts = data.GetVerts()
        result["verts_connectivity"] = summary(verts.GetConnectivityArray(), [])
        result["verts_offsets"] = summary(verts.GetOffsetsArray(), [])

    array = data.GetPointData().GetArray(array_name)
    if array is None:
        point_data = data.GetPointData()
        present = [point_data.GetArrayName(i) for i in range(point_data.GetNumberOfArrays())]
        raise ReadFailure(f"{path}: no point-data array named '{array_name}' (present: {present})", 2)
    result["array"] = summary(array, indices)
    result["warnings"] = warnings
    if parallel:
        result["pieces"] = sources
    return result


def read_collection(path, array_name, indices, collector):
    if not os.path.isfile(path):
        raise ReadFailure(f"{path}: no such file")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise ReadFailure(f"{path}: not well-formed XML: {error}")
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ReadFailure(f"{path}: not a VTK Collection file (root <{root.tag} type={root.get('type')!r}>)")
    collection = root.find("Collection")
    if collection is None:
        raise ReadFailure(f"{path}: no <Collection> element")
    directory = os.path.dirname(os.path.abspath(path))
    datasets = []
    for element in collection.findall("DataSet"):
        file_name = element.get("file")
        timestep = element.get("timestep")
        if file_name is None or timestep is None:
            raise ReadFailure(f"{path}: a <DataSet> lacks the file or timestep attribute")
        entry = read_dataset(os.path.join(directory, file_name), array_name, indices, collector)
        entry["timestep"] = float(timestep)
        entry["dataset_file"] = file_name
        datasets.append(entry)
    return {"file": path, "type": "Collection", "datasets": datasets}



def strict(value):
    """Standard JSON, which has no NaN or infinities: those floats become the strings "NaN",
    "Infinity" and "-Infinity" (Python's spelling), so that strict readers parse the output."""
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    return value

def main(argv):
    if len(argv) not in (3, 4):
        print(__doc__, file=sys.stderr)
        return 3
    path, array_name = argv[1], argv[2]
    indices = []
    if len(argv) == 4 and argv[3]:
        try:
            indices = [int(token) for token in argv[3].split(",")]
        except ValueError:
            print(f"read_vtk.py: INDICES must be comma-separated integers, got '{argv[3]}'", file=sys.stderr)
            return 3
    collector = MessageCollector()
    try:
        if path.lower().endswith(".pvd"):
            result = read_collection(path, array_name, indices, collector)
        else:
            result = read_dataset(path, array_name, indices, collector)
    except ReadFailure as failure:
        print(f"read_vtk.py: {failure}", file=sys.stderr)
        return failure.status
    json.dump(strict(result), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
