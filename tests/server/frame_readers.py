"""Reads magalign's exported frames with VTK itself (Debian python3-vtk9): every .vtp of
DIR/vtp through vtkXMLPolyDataReader, DIR/vtp/frames.pvd through vtkXMLCollectionReader,
and compares points and point data with the extended XYZ files of the same frames.
Usage: /usr/bin/python3 frame_readers.py DIR (with DIR/vtp and DIR/extxyz). Exit 1 on a
mismatch, saying which."""
import os
import re
import sys

import vtk


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def read_extxyz(path):
    with open(path) as f:
        n = int(f.readline())
        comment = f.readline()
        rows = [f.readline().split() for _ in range(n)]
    props = re.search(r'Properties=(\S+)', comment).group(1).split(':')
    cols, at = {}, 0
    for k in range(0, len(props), 3):
        cols[props[k]] = (at, int(props[k + 2]))
        at += int(props[k + 2])
    time = float(re.search(r'Time=(\S+)', comment).group(1))
    return n, cols, rows, time


def column(rows, cols, name, k=0):
    return [float(r[cols[name][0] + k]) for r in rows]


def main(top):
    vtp_dir, xyz_dir = os.path.join(top, 'vtp'), os.path.join(top, 'extxyz')
    names = sorted(f for f in os.listdir(vtp_dir) if f.endswith('.vtp'))
    if not names:
        fail('no .vtp files in ' + vtp_dir)
    times = []
    for name in names:
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(vtp_dir, name))
        reader.Update()
        if reader.GetErrorCode() != 0:
            fail(f'{name}: VTK error code {reader.GetErrorCode()}')
        poly = reader.GetOutput()
        n, cols, rows, time = read_extxyz(os.path.join(xyz_dir, name[:-4] + '.xyz'))
        times.append(time)
        if poly.GetNumberOfPoints() != n or poly.GetNumberOfVerts() != n:
            fail(f'{name}: {poly.GetNumberOfPoints()} points, {poly.GetNumberOfVerts()} vertices, expected {n}')
        pts = [poly.GetPoint(i) for i in range(n)]
        pd = poly.GetPointData()
        for array, comps in (('radius', 1), ('moment', 3), ('cos_phi', 1), ('body', 1), ('id', 1)):
            a = pd.GetArray(array)
            if a is None or a.GetNumberOfComponents() != comps or a.GetNumberOfTuples() != n:
                fail(f'{name}: point data {array} missing or of the wrong shape')
        if pd.GetScalars() is None or pd.GetScalars().GetName() != 'cos_phi':
            fail(f'{name}: the active scalars are not cos_phi')
        moment = [pd.GetArray('moment').GetTuple3(i) for i in range(n)]
        for k in range(3):
            if max(abs(p[k] - q) for p, q in zip(pts, column(rows, cols, 'pos', k))) > 1e-15:
                fail(f'{name}: points differ from the extended XYZ positions, axis {k}')
            if max(abs(p[k] - q) for p, q in zip(moment, column(rows, cols, 'moment', k))) > 1e-8:
                fail(f'{name}: moments differ from the extended XYZ ones, axis {k}')
        cos = [pd.GetArray('cos_phi').GetValue(i) for i in range(n)]
        if max(abs(p - q) for p, q in zip(cos, column(rows, cols, 'cos_phi'))) > 1e-8:
            fail(f'{name}: cos_phi differs')
        tv = poly.GetFieldData().GetArray('TimeValue')
        if tv is None or abs(tv.GetValue(0) - time) > 1e-15:
            fail(f'{name}: TimeValue field data missing or not {time}')

    # VTK 9.1's Python has no .pvd reader (that is ParaView's vtkPVDReader): the collection
    # is parsed with VTK's XML parser, the one under ParaView's reader, and every data set
    # it names read as above.
    parser = vtk.vtkXMLDataParser()
    parser.SetFileName(os.path.join(vtp_dir, 'frames.pvd'))
    if not parser.Parse():
        fail('frames.pvd: VTK cannot parse it')
    root = parser.GetRootElement()
    if root.GetName() != 'VTKFile' or root.GetAttribute('type') != 'Collection':
        fail('frames.pvd: not a VTKFile of type Collection')
    collection = root.FindNestedElementWithName('Collection')
    if collection is None:
        fail('frames.pvd: no Collection element')
    steps = []
    for k in range(collection.GetNumberOfNestedElements()):
        e = collection.GetNestedElement(k)
        if e.GetName() != 'DataSet':
            fail(f'frames.pvd: a {e.GetName()} element in the collection')
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(vtp_dir, e.GetAttribute('file')))
        reader.Update()
        tv = reader.GetOutput().GetFieldData().GetArray('TimeValue')
        if tv is None or abs(tv.GetValue(0) - float(e.GetAttribute('timestep'))) > 1e-15:
            fail(f'frames.pvd: {e.GetAttribute("file")} is not the frame at {e.GetAttribute("timestep")} s')
        steps.append(float(e.GetAttribute('timestep')))
    if sorted(steps) != steps or len(steps) != len(names) or any(abs(a - b) > 1e-15 for a, b in zip(steps, times)):
        fail(f'frames.pvd: times {steps}, expected those of the frames {times}')
    print(f'read {len(names)} .vtp files and frames.pvd ({len(steps)} time steps) with VTK {vtk.vtkVersion.GetVTKVersion()}')


main(sys.argv[1])
