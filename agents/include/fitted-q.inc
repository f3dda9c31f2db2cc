// Fitted Q iteration beside Q(lambda) on the same FA (II-B): the four-tuples of each episode
// are stored; every N_FQI = 3 episodes one iteration over the samples of the N_smp = 10 best
// episodes by return, by gradient descent on least squares with alpha = 0.05. The paper does
// not say how many passes each iteration's fit makes; 3 is the default of its authors' library
// (SkyAI's MaxNumberOfSLIteration), and it learns faster here than 1 (docs/results.md).

module FittedQ fqi
fqi.config = { gamma = 0.95  alpha = 0.05  interval = 3  top_episodes = 10  epochs = 3 }

connect task.end_of_episode, fqi.end_of_episode
connect manager.episode_start, fqi.episode_start
connect task.state, fqi.state
connect task.reward, fqi.reward
connect task.selectable, fqi.selectable
connect learner.action, fqi.action
connect manager.episode_end, fqi.episode_end
connect basis.features, fqi.features
connect q.fa, fqi.fa
