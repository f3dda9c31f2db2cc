// The function approximators every method of the paper shares (IV-B): 405 Gaussians on a
// 3 x 9 x 5 x 3 grid over the state (11) x = (mode_st, x_cm, y_cm, mode_pst), and the
// LFA-NGnets Q_chst (2 actions: to-R, to-L) and Q_dwnft (1 action: down), parameters zero.
// No FA states its number of features: each takes the basis's 405 through the learner that
// reads both (`skyrs check` refuses an FA that nothing sizes).
//
// Stance modes are coded left = +1, double = 0, right = -1 (docs/humanoid.md); the CoM is
// measured from the centre of the feet, in metres.

module NGnet basis
module LinearFA q_chst
module LinearFA q_dwnft

basis.config = {
  levels = (3, 9, 5, 3)
  min = (-1.0, -0.2, -0.12, -1.0)
  max = (1.0, 0.2, 0.12, 1.0)
  width_scale = 0.5
}
q_chst.config = { actions = 2 }
q_dwnft.config = { actions = 1 }
