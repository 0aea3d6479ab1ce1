"""Scratch: success_region.py with the pads' torsional (spin) friction set to argv[1] m (what-if)."""
import sys, os
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "..")
sys.path.insert(0, root); sys.path.insert(0, os.path.join(root, "benchmarks"))
from tasks import gripper
spin = sys.argv[1]
f = gripper.PAD_FRICTION.split(); f[2] = spin; f = " ".join(f)
d = list(gripper.pad_pairs.__defaults__); d[0] = f; gripper.pad_pairs.__defaults__ = tuple(d)
print("pad friction", f, flush=True)
import success_region
success_region.main(sys.argv[2:])
