//! The learner's side of the episode protocol of [`crate::task`]: the slots every learner
//! takes from a task ([`EpisodePort`]) and the bookkeeping between them
//! ([`PendingTransition`]), written once for every learner.
//!
//! A learner answers each `state` x' by first learning the pending transition (x, u, R, x'),
//! R the rewards summed since u, bootstrapping from V(x'), and then choosing u' at x', which
//! becomes pending. `end_of_episode(true)` (terminal) learns the pending transition with
//! V(x') = 0. `end_of_episode(false)` (cut off) drops it: the transition into the cut-off
//! state was learned when that state arrived, and the action answering it is ignored by the
//! task. What "learning" means stays with the learner (an update, or a recorded sample).
//!
//! The `state` slot is not here: its type is the learner's (an index for a table, a vector
//! for a function approximator), so each learner declares it next to the port set it flattens.

use skyrs_api::{ModuleError, Ports, Value, expect};

/// The slots every learner takes from a task, besides `state`. Flatten them into a learner's
/// ports with `#[port(flatten)] Episode(EpisodePort)`.
#[derive(Ports)]
pub enum EpisodePort {
    /// an episode starts (the payload is its number): nothing is pending, no reward is summed
    #[port(slot, Int, required)]
    EpisodeStart,
    /// reward of the last action (several are summed)
    #[port(slot, Real, required)]
    Reward,
    /// the episode ended; true: terminal, learn the pending transition with V(x') = 0; false (cut off): drop it
    #[port(slot, Bool, required)]
    EndOfEpisode,
}

/// A transition ready to learn: x, the action u taken there, and the rewards R summed since.
/// It is spent: the learner may move the buffers out (they are overwritten before the next
/// transition is pending).
#[derive(Debug)]
pub struct Transition<'a, S, A> {
    pub state: &'a mut S,
    pub action: &'a mut A,
    pub reward: f64,
}

/// What an episode slot leaves the learner to do, once [`PendingTransition::on_signal`] has
/// done the bookkeeping.
#[derive(Debug)]
pub enum EpisodeEvent<'a, S, A> {
    /// `episode_start(n)` (n < 0 reads as 0): reset what the learner keeps per episode, e.g.
    /// its traces.
    Started(u64),
    /// `reward(r)`, now summed into the pending transition's reward; a learner that keeps the
    /// episode's return adds it there.
    Rewarded(f64),
    /// `end_of_episode(true)` with a transition pending: learn it with V(x') = 0.
    Terminal(Transition<'a, S, A>),
    /// `end_of_episode` with nothing to learn: cut off, or nothing was pending.
    Ended,
}

/// The transition a learner has pending between events: the state x and the action u chosen
/// there, awaiting the next state, and the rewards summed since u.
///
/// x and u are kept in place between transitions, so a learner whose states or actions hold
/// vectors writes each decision into the buffers of the last one instead of allocating.
#[derive(Clone, Debug, Default)]
pub struct PendingTransition<S, A> {
    state: S,
    action: A,
    pending: bool,
    reward: f64,
}

impl<S, A> PendingTransition<S, A> {
    /// Does the bookkeeping of one of the [`EpisodePort`] slots.
    #[inline]
    pub fn on_signal(
        &mut self,
        port: EpisodePort,
        value: &Value,
    ) -> Result<EpisodeEvent<'_, S, A>, ModuleError> {
        Ok(match port {
            EpisodePort::EpisodeStart => {
                self.start_episode();
                EpisodeEvent::Started(value.as_int().map_or(0, |n| n.max(0) as u64))
            }
            EpisodePort::Reward => {
                let reward: f64 = expect(port, value)?;
                self.add_reward(reward);
                EpisodeEvent::Rewarded(reward)
            }
            // Anything but `true` (a payload that is not a bool too) is a cut-off: V(x') = 0 is
            // used only when the task says the state is terminal.
            EpisodePort::EndOfEpisode => match self.end_episode(value.as_bool() == Some(true)) {
                Some(t) => EpisodeEvent::Terminal(t),
                None => EpisodeEvent::Ended,
            },
        })
    }

    /// An episode starts: nothing pending, nothing summed.
    pub fn start_episode(&mut self) {
        self.pending = false;
        self.reward = 0.0;
    }

    /// Adds the reward of the pending action.
    #[inline]
    pub fn add_reward(&mut self, reward: f64) {
        self.reward += reward;
    }

    /// A state arrived: the pending transition, to learn bootstrapping from that state (`None`
    /// at an episode's first state). Nothing is pending until [`set_pending`](Self::set_pending)
    /// or [`set_pending_in_place`](Self::set_pending_in_place), and the reward sum starts
    /// again (for the action about to be chosen).
    #[inline]
    pub fn next_state(&mut self) -> Option<Transition<'_, S, A>> {
        let reward = std::mem::replace(&mut self.reward, 0.0);
        std::mem::take(&mut self.pending).then_some(Transition {
            state: &mut self.state,
            action: &mut self.action,
            reward,
        })
    }

    /// The episode ended: the pending transition if it ended in a terminal state (to learn
    /// with V(x') = 0), `None` if cut off (dropped) or if nothing was pending. Afterwards
    /// nothing is pending or summed.
    pub fn end_episode(&mut self, terminal: bool) -> Option<Transition<'_, S, A>> {
        let reward = std::mem::replace(&mut self.reward, 0.0);
        (std::mem::take(&mut self.pending) && terminal).then_some(Transition {
            state: &mut self.state,
            action: &mut self.action,
            reward,
        })
    }

    /// The learner chose `action` in `state` (the state that just arrived): it is pending.
    #[inline]
    pub fn set_pending(&mut self, state: S, action: A) {
        let (s, a) = self.set_pending_in_place();
        *s = state;
        *a = action;
    }

    /// [`set_pending`](Self::set_pending) in place: the pair is pending from now on, and the
    /// returned buffers (holding the last pair) are for the learner to overwrite with it.
    #[inline]
    pub fn set_pending_in_place(&mut self) -> (&mut S, &mut A) {
        self.pending = true;
        (&mut self.state, &mut self.action)
    }

    /// The pending (x, u), if any.
    pub fn pending(&self) -> Option<(&S, &A)> {
        self.pending.then_some((&self.state, &self.action))
    }

    /// The pending (x, u), to complete it (a recorder's action arrives after its state).
    pub fn pending_mut(&mut self) -> Option<(&mut S, &mut A)> {
        self.pending.then_some((&mut self.state, &mut self.action))
    }

    /// The rewards summed since the pending action (or since the last state or episode start).
    pub fn reward_sum(&self) -> f64 {
        self.reward
    }

    /// Puts back what [`pending`](Self::pending) and [`reward_sum`](Self::reward_sum) read
    /// (checkpoints).
    pub fn restore(&mut self, pending: Option<(S, A)>, reward: f64) {
        match pending {
            Some((state, action)) => self.set_pending(state, action),
            None => self.pending = false,
        }
        self.reward = reward;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Table = PendingTransition<usize, usize>;

    /// The pending transition as (x, u, R) after `next_state` or `end_episode`.
    fn spent(t: Option<Transition<'_, usize, usize>>) -> Option<(usize, usize, f64)> {
        t.map(|t| (*t.state, *t.action, t.reward))
    }

    #[test]
    fn a_state_learns_the_pending_transition_with_the_rewards_summed_since_its_action() {
        let mut p = Table::default();
        p.start_episode();
        // The first state has nothing to learn; a reward before it (the protocol sends none)
        // is not carried over.
        p.add_reward(9.0);
        assert_eq!(spent(p.next_state()), None);
        assert_eq!(p.reward_sum(), 0.0);
        p.set_pending(3, 1);
        assert_eq!(p.pending(), Some((&3, &1)));
        // Two rewards for one action: R = 0.5 + 0.25 = 0.75.
        p.add_reward(0.5);
        p.add_reward(0.25);
        assert_eq!(spent(p.next_state()), Some((3, 1, 0.75)));
        // Spent: nothing pending, the sum starts again.
        assert_eq!(p.pending(), None);
        assert_eq!(p.reward_sum(), 0.0);
        p.set_pending(4, 0);
        p.add_reward(-1.0);
        assert_eq!(spent(p.next_state()), Some((4, 0, -1.0)));
    }

    #[test]
    fn a_terminal_end_learns_the_pending_transition_and_a_cut_off_drops_it() {
        let mut p = Table::default();
        p.set_pending(2, 3);
        p.add_reward(1.0);
        p.add_reward(2.0);
        assert_eq!(spent(p.end_episode(true)), Some((2, 3, 3.0)));
        assert_eq!((p.pending(), p.reward_sum()), (None, 0.0));
        // Nothing pending: nothing to learn, terminal or not.
        assert_eq!(spent(p.end_episode(true)), None);
        // Cut off: reward, state (learned from), then the end drops the answer to that state.
        p.set_pending(0, 1);
        p.add_reward(-1.0);
        assert_eq!(spent(p.next_state()), Some((0, 1, -1.0)));
        p.set_pending(5, 2);
        assert_eq!(spent(p.end_episode(false)), None);
        assert_eq!((p.pending(), p.reward_sum()), (None, 0.0));
    }

    #[test]
    fn an_episode_start_forgets_the_pending_transition_and_the_sum() {
        let mut p = Table::default();
        p.set_pending(1, 1);
        p.add_reward(4.0);
        p.start_episode();
        assert_eq!((p.pending(), p.reward_sum()), (None, 0.0));
        assert_eq!(spent(p.next_state()), None);
    }

    #[test]
    fn the_slots_do_the_bookkeeping_and_say_what_is_left_to_learn() {
        let mut p = Table::default();
        let started = p.on_signal(EpisodePort::EpisodeStart, &Value::Int(7));
        assert!(matches!(started, Ok(EpisodeEvent::Started(7))));
        let negative = p.on_signal(EpisodePort::EpisodeStart, &Value::Int(-2));
        assert!(matches!(negative, Ok(EpisodeEvent::Started(0))));
        p.set_pending(6, 2);
        let rewarded = p.on_signal(EpisodePort::Reward, &Value::Real(1.5));
        assert!(matches!(rewarded, Ok(EpisodeEvent::Rewarded(1.5))));
        p.on_signal(EpisodePort::Reward, &Value::Real(-0.5))
            .unwrap();
        match p.on_signal(EpisodePort::EndOfEpisode, &Value::Bool(true)) {
            Ok(EpisodeEvent::Terminal(t)) => {
                assert_eq!((*t.state, *t.action, t.reward), (6, 2, 1.0))
            }
            other => panic!("expected a terminal transition, got {other:?}"),
        }
        p.set_pending(6, 2);
        let cut_off = p.on_signal(EpisodePort::EndOfEpisode, &Value::Bool(false));
        assert!(matches!(cut_off, Ok(EpisodeEvent::Ended)));
        assert_eq!(p.pending(), None);
        let err = p
            .on_signal(EpisodePort::Reward, &Value::Bool(true))
            .unwrap_err();
        assert!(err.to_string().contains("port `reward`"), "{err}");
    }

    /// The buffers of the last pair are handed back for the next one, and a checkpoint's pair
    /// and sum are put back as they were.
    #[test]
    fn pairs_are_written_in_place_and_restored() {
        let mut p = PendingTransition::<Vec<f64>, usize>::default();
        let (x, u) = p.set_pending_in_place();
        x.extend([1.0, 2.0]);
        *u = 4;
        let t = p.next_state().unwrap();
        assert_eq!((t.state.as_slice(), *t.action), (&[1.0, 2.0][..], 4));
        let (x, _) = p.set_pending_in_place();
        assert_eq!(x, &[1.0, 2.0], "the last pair's buffer, to overwrite");
        if let Some((_, u)) = p.pending_mut() {
            *u = 5;
        }
        assert_eq!(p.pending().map(|(_, u)| *u), Some(5));
        let mut q: Table = PendingTransition::default();
        q.restore(Some((3, 1)), 0.25);
        assert_eq!((q.pending(), q.reward_sum()), (Some((&3, &1)), 0.25));
        q.restore(None, 0.0);
        assert_eq!(q.pending(), None);
    }
}
