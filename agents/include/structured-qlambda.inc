// Peng's Q(lambda) on the structured FA Q = Q_chst (+) Q_dwnft (+) Q_sf (eqs. 7-10), with the
// paper's settings: gamma 0.95, lambda 0.9 with replacing traces,
// alpha = max(0.05, 0.3 exp(-0.002 N_eps)), tau = exp(-0.002 N_eps).

module StructuredFA q
module QLambda learner

learner.config = {
  gamma = 0.95
  lambda = 0.9
  trace = "replacing"
  alpha = { init = 0.3, decay = 0.002, min = 0.05 }
  tau = { init = 1.0, decay = 0.002 }
}

// sub-space p of the structured FA is the p-th link of `sub`, in connection order: 0 chst,
// 1 dwnft, 2 sf (as the primitives)
connect q_chst.fa, q.sub
connect q_dwnft.fa, q.sub
connect q_sf.fa, q.sub
connect q.fa, learner.fa

include "learner-wiring.inc"
