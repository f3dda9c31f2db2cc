// A learner named `learner` on the walking task, with the NGnet `basis` as its features.
// (The order of the connections does not matter: the learner reads `episode` when an episode
// starts, so its terminal update uses the schedules of the episode that ended even though the
// manager publishes the next number while it handles end_of_episode.)

connect basis.features, learner.features
connect task.end_of_episode, learner.end_of_episode
connect manager.episode_start, learner.episode_start
connect manager.episode, learner.episode
connect task.state, learner.state
connect task.reward, learner.reward
connect task.selectable, learner.selectable
connect learner.action, prims.action
