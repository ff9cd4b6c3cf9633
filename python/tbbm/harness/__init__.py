"""The harness: what every engine shares around the laws, in NumPy: the leap-frog's damping and
energies (dynamics), records, stop rules and expectations (records), result files (output)."""
