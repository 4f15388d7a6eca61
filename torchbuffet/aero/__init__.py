"""Section aerodynamics: buffeting loads, admittance, flutter derivatives, RFA, self-excited
forces."""
