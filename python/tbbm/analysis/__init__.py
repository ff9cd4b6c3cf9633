"""Analysis of run folders: what a case's records mean (fc', Ec, eps_c, nu_c, plots)."""
