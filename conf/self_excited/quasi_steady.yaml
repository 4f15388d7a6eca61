# Thesis case 1: quasi-steady self-excited forces (Eq. 5.5) through the consistent element
# aeroelastic stiffness and damping matrices (Appendix 1, derived afresh: ERRATA 14), assembled
# along the deck (the thesis's Matrix27 elements) and projected to full modal matrices.
name: quasi_steady
discretisation: consistent   # or "lumped" (tributary lengths)
lateral: true                # include the drag-direction terms
