// Q_sf^disc: an LFA-NGnet over U_sf discretised on a 3 x 3 grid; the primitives map action
// index i to the grid point (first axis slowest) of prims.sf_grid_* (+-5 cm by default).
module LinearFA q_sf
q_sf.config = { actions = 9 }
prims.config = { sf_grid_min = (-0.05, -0.05)  sf_grid_max = (0.05, 0.05)  sf_grid_levels = (3, 3) }
