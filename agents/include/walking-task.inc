// The walking task of the paper (section IV): the humanoid simulator, the embedded balancer,
// the action primitives and the walking task, with the learning manager and the logs
// (episodes.csv; trajectory.csv, com-trajectory.svg and snapshots.svg of the best episode;
// replay.html, an animation of the best and the last episode to open in a browser).
//
// An agent that includes this adds a policy and wires it like a learner:
//   connect task.state, POLICY.state            (a decision is needed: state (11))
//   connect POLICY.action, prims.action         (sub-space 0 chst, 1 dwnft, 2 sf)
// and, for a learner, also task.reward, task.end_of_episode, task.selectable (P(x) of (12)),
// manager.episode_start and manager.episode.
//
// The robot model: `sim.config.urdf` defaults to "models/humanoid.urdf", looked up in this
// file's folder and then in each folder above it, so the repository's models/ is found.
// Docs: docs/humanoid.md (the per-physics-step event chain, the modules, measured figures).

module LearningManager manager
module HumanoidSimulator sim
module Balancer balancer
module WalkPrimitives prims
module WalkingTask task
module RewardAccumulator rewards
module EpisodeLogger log
module TrajectoryRecorder trajectory

manager.config = { episodes = 1 }

// An episode starts: slots run in this order, so the simulator is back at t = 0 before the
// task reads it and emits the first state.
connect manager.episode_start, sim.reset
connect manager.episode_start, balancer.reset
connect manager.episode_start, prims.reset
connect manager.episode_start, rewards.reset
connect manager.episode_start, trajectory.episode_start
connect manager.episode_start, task.episode_start
connect task.end_of_episode, manager.end_of_episode
connect task.end_of_episode, prims.halt

// One physics step while an action runs (four deliveries, plus the recorder's):
// prims.drive -> balancer.update -> sim.step -> sim.stepped -> task.stepped -> task.next_step
// -> prims.stepped -> (next prims.drive, or prims.action_done when the action has ended).
connect prims.drive, balancer.update
connect balancer.updated, sim.step
connect sim.stepped, task.stepped
connect sim.stepped, trajectory.stepped
connect task.next_step, prims.stepped
connect prims.action_done, task.action_done

// Values read on demand (published in place, no copies per step beyond the observation).
connect balancer.targets, sim.targets
connect sim.observation, balancer.observation
connect sim.robot, balancer.robot
connect prims.reference, balancer.reference
connect sim.observation, prims.observation
connect sim.robot, prims.robot
connect sim.observation, task.observation
connect prims.reference, task.reference
connect sim.observation, trajectory.observation
connect sim.robot, trajectory.robot
connect rewards.sum, trajectory.return
connect prims.reference, trajectory.reference
connect prims.running, trajectory.primitive

// Logs.
connect task.reward, rewards.reward
connect manager.episode_end, trajectory.episode_end
connect manager.episode_end, log.episode_end
connect rewards.sum, log.return
connect rewards.count, log.steps
connect task.report, log.report
