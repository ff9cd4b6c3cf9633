"""Cases: scene files written from a case's parameters (the paper's tests as data)."""
