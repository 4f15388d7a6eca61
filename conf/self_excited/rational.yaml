# Thesis case 2: Lin's unsteady model (Eqs. 5.20-5.21) from the rational-function fit of the
# Appendix 2 flutter derivatives (aero.rfa), with lag states advanced exactly (ERRATA 10).
name: rational
discretisation: lumped
# The Qingzhou data have no P* derivatives: by default there are no lateral self-excited terms,
# as in the thesis; "quasi_steady" adds the quasi-steady drag terms.
lateral: none
