"""Scratch: success_region.py with the hands' impedance weld softened by a factor (what-if)."""
import math, sys
import os
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "..")
sys.path.insert(0, root); sys.path.insert(0, os.path.join(root, "benchmarks"))
from tasks import gripper
s = float(sys.argv[1])
gripper.WELD_SOLREF = (gripper.WELD_SOLREF[0] * s, gripper.WELD_SOLREF[1] * math.sqrt(s))
import success_region
success_region.main(sys.argv[2:])
