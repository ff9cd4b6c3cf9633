# post_bonding_hook for scripts/uniaxial_compression.py (runs inside yade with the script's globals).
# Experiment: read eq 34's "limited to between zero and twice the mean" as a truncated normal
# (redraw N until every strength lies in [0, 2 S_mean]) instead of clipping. Clipping at cov 0.8
# gives 10.6 % of bonds a strength of exactly 0 (they break in the bonding step) and 10.6 % exactly
# 2 S_mean. Bonds drawn in range keep their strengths; the clipped ones get a new N.
K_STRENGTH, K_FAILURE = 32, 36  # core/include/tbbm/timoshenko_bond.hpp: kStrength, kFailure
_rng = np.random.default_rng(int(P["seed"]))
_bound = 1.0 / max(P["cov_T"], P["cov_S"])  # |N| <= bound keeps both strengths in [0, 2 mean]
_redrawn = 0
for _I in O.interactions:
	_ph = _I.phys
	if not (isinstance(_ph, TimoshenkoBondPhys) and _ph.isBonded):
		continue
	_s = list(_ph.bondState)
	assert _s[K_STRENGTH] == _ph.tensileStrength, "bond state layout changed"
	if 0.0 < _s[K_STRENGTH] < 2.0 * P["S_T"]:
		continue
	while True:
		_N = _rng.standard_normal()
		if abs(_N) <= _bound:
			break
	_s[K_STRENGTH] = P["S_T"] * (1.0 + P["cov_T"] * _N)
	_s[K_STRENGTH + 2] = P["S_S_factor"] * P["S_T"] * (1.0 + P["cov_S"] * _N)
	_s[K_FAILURE] = 0.0  # zero-strength bonds failed in the bonding step: revive them
	_ph.bondState = _s
	_ph.intact = True
	_ph.failureIter = -1
	_redrawn += 1
print("uniaxial_compression: hook redraw_strength_tail: %d clipped bonds redrawn" % _redrawn)
