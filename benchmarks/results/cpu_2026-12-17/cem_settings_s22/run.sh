# Session 22, the project's 2-core CPU (AMD EPYC), C engine: the 180 paper-budget trials of
# ranking_bound.py --rankings sensed under other CEM settings (output.txt, one line each), and
# the issue's 3-trial command (seed 0) for the best of them.
cd "$(dirname "$0")"
python probe.py baseline
for v in "smooth1 smoothing=1.0" "smooth05 smoothing=0.5" "floors floor_s=0.03 floor_q=0.008" \
         "nomean include_mean=False" "elites2 elites=2" "anti antithetic=True" "scale15 demo_sigma_scale=1.5" \
         "floors_smooth05 floor_s=0.03 floor_q=0.008 smoothing=0.5" \
         "floors_smooth05_anti floor_s=0.03 floor_q=0.008 smoothing=0.5 antithetic=True" \
         "floors_hi floor_s=0.05 floor_q=0.012"; do python probe.py $v; done
python probe.py issue_floors floor_s=0.03 floor_q=0.008 "seeds=(0,)" trials=3
python probe.py issue_baseline "seeds=(0,)" trials=3
# results: see output.txt. Defaults: smoothing 0.7, floor_s 0.01, floor_q 0.004, elites 3, mean
# included, demo_sigma_scale 2. All 124-137/180 (69-76 %); the issue's command 12/18 for both.
# Session 28 (2026-12-18, another machine of the same kind): the default again (129 there, as in
# sessions 8-20) and elites 1 (125).
python probe.py baseline
python probe.py elites1 elites=1
