"""The `tbbm` command line: tbbm.cli.main (run, verify, analyse, ...) and the subcommands of
tbbm.cli.uniaxial (uniaxial, calibrate, table4) and tbbm.cli.study (study)."""
