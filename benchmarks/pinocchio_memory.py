"""Memory of Pinocchio's data versus the joint count: the basis of the ``joints`` limit.

Builds an n-joint serial chain (the shape of ``chain-N``, beyond its 64-link cap) in a
fresh process per n, creates one ``pinocchio.Data`` and prints the growth of the
maximum resident size, and the constant c of ``c n³`` that
:func:`mrms.robots.validation._bounds.pinocchio_data_bytes` uses::

    python benchmarks/pinocchio_memory.py [50 100 150 200]
"""

from __future__ import annotations

import subprocess
import sys

_CHILD = r"""
import resource, sys
import pinocchio as pin
n = int(sys.argv[1])
inertial = ('<inertial><mass value="1"/><origin xyz="0 0 0.05"/><inertia ixx="0.01" '
            'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')
parts = ['<robot name="c"><link name="l0">' + inertial + '</link>']
for k in range(1, n + 1):
    parts.append(f'<link name="l{k}">{inertial}</link><joint name="j{k}" type="revolute">'
                 f'<parent link="l{k-1}"/><child link="l{k}"/><origin xyz="0 0 0.1"/>'
                 '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="2"/>'
                 '</joint>')
model = pin.buildModelFromXML("".join(parts) + "</robot>")
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
data = model.createData()
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print((after - before) * 1024)
"""


def main(sizes: list[int]) -> None:
    print(f"{'joints':>7} {'Data [MB]':>10} {'c = bytes / n^3':>16}")
    for n in sizes:
        out = subprocess.run([sys.executable, "-c", _CHILD, str(n)], capture_output=True,
                             text=True, check=True).stdout
        grown = int(out.strip().splitlines()[-1])
        print(f"{n:>7} {grown / 1e6:>10.1f} {grown / n**3:>16.1f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [50, 100, 150, 200])
