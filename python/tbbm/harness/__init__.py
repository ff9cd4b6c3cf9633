"""The harness: what every engine shares around the laws (records, stop rules, expectations); NumPy only."""
