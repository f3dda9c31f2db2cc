// A decision log for an agent whose learner is named `learner`: one JSON line per decision in
// the run directory's decisions.jsonl (state, action, value, tau, the alternatives with their
// values and probabilities, the reward the action earned, and the task's report when the
// decision was made). Read it with `skyrs decisions RUN_DIR`.
//
//   // my-run.agent, beside the agent it logs:
//   include "s-wf-qlfqi.agent"
//   include "include/decision-log.inc"
//
// Every 10th episode by default; `--set decisions.every=1` logs each one (a 75 s walking
// episode of ~740 decisions is ~1 MB).

module DecisionLogger decisions
decisions.config = { every = 10 }

connect learner.decision, decisions.decision
connect task.reward, decisions.reward
connect task.end_of_episode, decisions.end_of_episode
connect manager.episode_start, decisions.episode_start
connect task.report, decisions.context
