# Session 12 (2-core CPU): scratch vs primitives-pretrained at mid size on clean labels, as
# session 11's clean_label_pretraining, evaluated on open_bottle's seven bottles: the training
# bottle, the three of other sizes (instances 1-3) and the three of other shapes added this
# session (4 square, 5 shouldered, 6 flask). The primitives checkpoint is retrained with
# session 8's command (its checkpoint was not kept).
cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
date
for s in 4 5; do
  for arm in m1 prim; do
    P=""; [ $arm = prim ] && P="--pretrained /tmp/shape/pre_prim/classification"
    python scripts/train.py --task open_bottle --steps 1000 $C --demo-noise-level 0 --nets regression --seed $s $P --out /tmp/shape/${arm}_$s > /tmp/shape/${arm}_$s.log 2>&1
    python scripts/evaluate.py --checkpoint /tmp/shape/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/shape/${arm}_$s/eval.json >> /tmp/shape/${arm}_$s.log 2>&1
    date
  done
done
echo ALLDONE
