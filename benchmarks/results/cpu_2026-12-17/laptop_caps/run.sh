# Session 20, the project's 2-core CPU, C engine: Table I's paper-budget trials (the sensed
# ranking replays finetune.py --task all --budget paper --init demo --demo-noise-level 3 trial for
# trial) after close_laptop's solver caps went from the scene's 4,8 to 6,12; and two what-ifs
# with every task at other caps. Compare with ../../cpu_2026-12-15/ranking_bound/ (caps 4,8).
python benchmarks/ranking_bound.py --tasks all --trials 10 --seeds 7,11,23 --rankings sensed --out runs/rb_own
python benchmarks/ranking_bound.py --tasks all --trials 3 --seeds 0 --rankings sensed --out runs/rb3_own
for c in 6,8 10,20; do
  python benchmarks/ranking_bound.py --tasks all --trials 10 --seeds 7,11,23 --rankings sensed --solver $c --out runs/rb_$c
  python benchmarks/ranking_bound.py --tasks all --trials 3 --seeds 0 --rankings sensed --solver $c --out runs/rb3_$c
done
# results (sensed ranking; open_bottle, close_laptop, insert_roll, close_zipper, stir, cut, all):
#   caps 4,8 (before):        26 20 25 30 7 21 = 129/180; issue command 12/18 (laptop 1/3)
#   laptop 6,12 (now):        26 20 25 30 7 21 = 129/180; issue command 12/18 (laptop 1/3);
#                             2 of the 30 laptop trials swap (seed 11 trials 2 and 9), 25 identical
#   every task 6,8 (what-if): 26 19 24 30 7 21 = 127/180; issue command 11/18 (laptop 0/3)
#   every task 10,20:         26 20 24 30 7 21 = 128/180; issue command 12/18
