# post_bonding_hook for scripts/uniaxial_compression.py (runs inside yade with the script's globals).
# Experiment: the paper's text says a bond fails when a stress "exceeds" its strength (strict >);
# our contract fails it when the stress reaches it (>=), so a zero-strength bond fails in the
# bonding step at zero stress. Here the zero-strength bonds get a strength of 1e-300 Pa, which
# under >= is the strict rule for them: they live until their first positive stress.
K_STRENGTH, K_FAILURE = 32, 36  # core/include/tbbm/timoshenko_bond.hpp: kStrength, kFailure
_kept = 0
for _I in O.interactions:
	_ph = _I.phys
	if not (isinstance(_ph, TimoshenkoBondPhys) and _ph.isBonded):
		continue
	_s = list(_ph.bondState)
	assert _s[K_STRENGTH] == _ph.tensileStrength, "bond state layout changed"
	if _s[K_STRENGTH] > 0.0:
		continue
	_s[K_STRENGTH] = _s[K_STRENGTH + 2] = 1e-300
	_s[K_FAILURE] = 0.0
	_ph.bondState = _s
	_ph.intact = True
	_ph.failureIter = -1
	_kept += 1
print("uniaxial_compression: hook keep_zero_strength_bonds: %d zero-strength bonds kept" % _kept)
