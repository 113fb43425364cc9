"""Point the CMake targets exported by the ROS 2 PyPI wheels at this venv's Python and NumPy.

The wheels were built in a manylinux container; their ``*__rosidl_generator_pyExport.cmake``
files name ``/opt/python/cp3XX-cp3XX/...`` include directories, which CMake rejects
("non-existent path") when an interface package links against them. Idempotent; run with the
venv's python after every ``pip install`` of ROS wheels. Exits 1 if a reference remains.
"""

from __future__ import annotations

import glob
import os
import re
import sys
import sysconfig

NUMPY = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_?core/include"
)
PYINC = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")


def main() -> int:
    import numpy

    py_inc, np_inc = sysconfig.get_paths()["include"], numpy.get_include()
    for folder, header in ((py_inc, "Python.h"), (np_inc, "numpy/ndarrayobject.h")):
        if not os.path.isfile(os.path.join(folder, header)):
            print(
                f"fix_ros_wheel_cmake: {header} not found under {folder}; "
                "install the CPython development headers (Debian: apt-get install python3-dev)",
                file=sys.stderr,
            )
            return 1
    files = glob.glob(os.path.join(sys.prefix, "share", "*", "cmake", "*.cmake"))
    changed = 0
    left = []
    for path in files:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        fixed = PYINC.sub(lambda _m: py_inc, NUMPY.sub(lambda _m: np_inc, text))
        if fixed != text:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(fixed)
            changed += 1
        if "/opt/python/" in fixed:
            left.append(path)
    print(f"fix_ros_wheel_cmake: rewrote {changed} file(s), {len(left)} still mention /opt/python")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
