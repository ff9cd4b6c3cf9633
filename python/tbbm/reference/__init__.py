"""Independent NumPy reference of the Timoshenko beam bond (docs/bond-algorithm.md).

Written from the paper and docs/bond-algorithm.md only; it shares no code with core/ (C++), so
that agreement between the two means something.
"""
