# Noise model of an open-vocabulary detector (DETIC in the paper).
# P(detect) = max_detect_prob * sigmoid(area_slope * ln(A / area50) - distance_slope * d), with A the
# instance's pixel area at the REAL camera resolution (camera.ref_scale^2 * simulated pixels) and d
# its mean distance (m). Default calibration (benchmarks/detector.py): a 9 cm cup on a table is found
# ~80% of the time at 1.5 m, ~70% at 2 m, ~12% at 4 m and ~3% at 5 m (100 trials each).
_target_: polo.perception.detector.DeticLikeDetector
area50: 2000.0             # real-camera pixel area (px^2) at which the area term is 50/50 (calibrated: see note)
area_slope: 2.0            # logistic slope per unit of ln(area)
distance_slope: 0.7        # logit penalty per metre of distance
max_detect_prob: 0.97      # even big close objects are sometimes missed
min_pixels: 1              # instances with fewer simulated pixels are never detected
detection_correlation: 0.6 # in [0, 1): persistence of misses of one instance across frames
score_close: 0.9           # mean score of a detection at distance 0
score_slope: 0.06          # score drop per metre
score_noise: 0.08          # std of the per-detection score noise
score_min: 0.3             # scores are clipped to [score_min, 1]
confusion_correlation: 0.6 # persistence of an instance's (mis)label across frames
confusion_score_scale: 0.85  # score factor of a confused (wrong-class) detection
false_positive_rate: 0.05  # expected goal false-positive blobs per frame (Poisson)
recp_false_positive_rate: 0.02  # expected receptacle false-positive blobs per frame
fp_radius: 12.0            # blob radius in real-camera pixels (clipped to the surface it lands on)
fp_score: 0.45             # mean score of a false positive
fp_score_noise: 0.1        # its std
boundary_noise: 0.3        # probability that a pixel in the 1-px band around a mask flips in/out
# confusion[true category][label] = P(a detected instance of `true category` is labelled `label`)
confusion:
  cup: {bowl: 0.08, vase: 0.04}
  bowl: {cup: 0.08, vase: 0.03}
  vase: {cup: 0.05, bottle: 0.05, bowl: 0.03}
  bottle: {vase: 0.06}
  book: {cellphone: 0.06}
  cellphone: {book: 0.06}
  apple: {toy: 0.05}
  toy: {apple: 0.05}
  table: {desk: 0.10, counter: 0.05}
  desk: {table: 0.10}
  counter: {table: 0.05, cabinet: 0.05}
  couch: {chair: 0.05, bed: 0.05}
  chair: {couch: 0.05, stool: 0.05}
  bed: {couch: 0.05}
  stool: {chair: 0.08}
  shelf: {cabinet: 0.05}
  cabinet: {shelf: 0.05, counter: 0.03}
