"""Time integrators (spec §7): Euler and predictor–corrector with the adaptive step."""
