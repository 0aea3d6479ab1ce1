# Session 15 (2-core CPU; run from anywhere, it changes to /work/main): a segmentation mask that
# spills over the object's edge (--mask-bleed 2: the silhouette grown by 2 pixels, so the cloud
# also holds the table beside and behind the bottle, about 17 % of its points), as the paper's
# MDETR masks may. (A) session 12's mid-size nets (scratch m1_*, primitives-pretrained prim_*,
# seeds 0-5, trained on exact masks; checkpoints kept in /tmp/shape) evaluated on bled clouds,
# same poses, seeds and TTA as their session-12 evaluation. (B) nets trained on a bled demo
# cloud too (seeds 0-2, both arms, session 12's command and primitives checkpoint), evaluated on
# bled clouds.
cd /work/main
O=/tmp/bleed
mkdir -p $O
date
for s in 0 1 2 3 4 5; do
  for arm in m1 prim; do
    python scripts/evaluate.py --checkpoint /tmp/shape/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 \
      --mask-bleed 2 --out $O/${arm}_${s}_eval_b2.json > $O/${arm}_${s}_eval_b2.log 2>&1
  done
  date
done
echo A_DONE
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
for s in 0 1 2; do
  for arm in m1 prim; do
    P=""; [ $arm = prim ] && P="--pretrained /tmp/shape/pre_prim/classification"
    python scripts/train.py --task open_bottle --steps 1000 $C --demo-noise-level 0 --nets regression --seed $s $P \
      --mask-bleed 2 --out $O/${arm}_${s}_b2 > $O/${arm}_${s}_b2.log 2>&1
    python scripts/evaluate.py --checkpoint $O/${arm}_${s}_b2 --task open_bottle --poses 10 --seed 1 --tta 8 \
      --mask-bleed 2 --out $O/${arm}_${s}_b2/eval.json >> $O/${arm}_${s}_b2.log 2>&1
    date
  done
done
echo ALLDONE
