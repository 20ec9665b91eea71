"""Reference numbers of Park, Lee & Kim (2019), with where they come from.

Each number says where in the paper it comes from; the tolerances are the ones the tests
accept (docs/model.md compares model and paper).
"""

# section 4.1: omega_h,theory for m = 10 kg, r_i/r_o = 0.2/1 m, beta = 1.7237e9 Pa, L = 5e4 m
OMEGA_H_THEORY_HZ = 22.9504
OMEGA_H_THEORY_TOL_HZ = 1e-4
# section 4.1: FFT of the simulated dynamic response
OMEGA_H_NUMERICAL_HZ = 23.0
OMEGA_H_NUMERICAL_TOL_HZ = 0.5
# section 4.1, eq. 7: spring for a 10 Hz mechanical mode -> integrated 25 Hz (25.034 by eq. 7)
SPRING_MECHANICAL_HZ = 10.00
SPRING_INTEGRATED_HZ = 25.03
SPRING_INTEGRATED_TOL_HZ = 0.01
# Fig. 4: pressure variation lowest at the mechanical frequency (spring known to the predictor)
PRESSURE_MIN_HZ, PRESSURE_MIN_TOL_HZ = 10.0, 0.5
# Figs. 4-5: spring unknown -> resonance and highest pressure variation at the integrated frequency
RESONANCE_HZ, RESONANCE_TOL_HZ = 25.0, 1.0
# section 4.2: FFT of the 2-cylinder model (l_h1 = 1.1 l_h, l_h2 = 0.9 l_h, no spring)
TWO_DOF_INTEGRATED_HZ = (32.27, 62.6)
TWO_DOF_INTEGRATED_TOL_HZ = (0.2, 0.4)
# section 4.4: FE modal analysis of the real plant
PLANT_MECHANICAL_HZ = (2.499, 5.446)
PLANT_MECHANICAL_TOL_HZ = (0.01, 0.02)
# section 4.4 / Fig. 15: extra peaks 49 -> 43 Hz (the 1st integrated mode)
PLANT_INTEGRATED_RANGE_HZ = (43.0, 49.5)
