#!/usr/bin/env bash
# MuJoCo Warp for the GPU machine (device tool), whose image has no warp-lang: its wheel (149 MB)
# is more than one call's working tree may carry (64 MiB). Here, once, from the repository root:
#   bash benchmarks/warp_pieces.sh
# downloads warp-lang 1.18.0, drops its CPU compiler (warp-clang.so: Warp's CPU device, not needed
# on a GPU; `import warp` and mjx.make_data work without it), packs the rest as tar.xz (89 MB) and
# splits it into .wp1/part00 and .wp2/part01 (both ignored by git). Then, on one warm machine,
# call after call (it goes back about 30 s after a call ends):
#   carry [".wp1"]: mkdir -p /root/wparts && cp .wp1/part* /root/wparts/
#   carry [".wp2"]: mkdir -p /root/wparts /root/wsite && cp .wp2/part* /root/wparts/ && cat /root/wparts/part* |
#     python3 -c "import sys,tarfile; tarfile.open(fileobj=sys.stdin.buffer, mode='r|xz').extractall('/root/wsite')"
#   carry [".whl"]: WARP_SITE=/root/wsite OUT=$OUT bash benchmarks/device_session.sh s47w TASK...   (or s47g)
# It prints the pieces' sha256: `cat /root/wparts/part* | sha256sum` there should print the same.
set -euo pipefail
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_34_x86_64 -d "$tmp" warp-lang==1.18.0
python3 -m pip install -q --no-deps --target "$tmp/site" "$tmp"/warp_lang-1.18.0-*.whl
rm "$tmp/site/warp/bin/warp-clang.so"
tar -cf - -C "$tmp/site" warp warp_lang-1.18.0.dist-info | xz -T2 -6 > "$tmp/warp.tar.xz"
split -b 44400000 -d "$tmp/warp.tar.xz" "$tmp/part"
mkdir -p .wp1 .wp2 && mv "$tmp/part00" .wp1/ && mv "$tmp/part01" .wp2/
grep -qx "/.wp1/" .git/info/exclude || printf '/.wp1/\n/.wp2/\n' >> .git/info/exclude
cat .wp1/part00 .wp2/part01 | sha256sum
rm -rf "$tmp"
