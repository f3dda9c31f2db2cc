//! `LearningManager`: runs a number of episodes.
//!
//! It emits `episode_start(n)`, waits for the task's `end_of_episode`, emits `episode_end(n)` and
//! then, unless `n + 1` episodes are done, `episode_start(n + 1)`. Because events are queued,
//! every handler of `episode_end` (loggers, fitted Q iteration, checkpoints) runs before any
//! handler of the next `episode_start`.

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    Ports, Value,
};

#[derive(Ports)]
enum Port {
    /// an episode begins; payload: its number, from 0
    #[port(signal, Int)]
    EpisodeStart,
    /// an episode ended; payload: its number
    #[port(signal, Int)]
    EpisodeEnd,
    /// the last episode ended
    #[port(signal, Unit)]
    RunEnd,
    /// the task ended the episode (payload: reached a terminal state)
    #[port(slot, Bool, required)]
    EndOfEpisode,
    /// number of the current episode (episodes done so far)
    #[port(out, Int)]
    Episode,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// how many episodes to run (`--episodes` overrides)
    #[config(default = 100)]
    episodes: i64,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "LearningManager",
        "Runs `episodes` episodes: episode_start(n) → (task) end_of_episode → episode_end(n) → episode_start(n+1) ...",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    if cfg.episodes < 0 {
        return Err(ConfigError::at("episodes", "must be at least 0"));
    }
    Ok(Box::new(LearningManager {
        episodes: cfg.episodes as u64,
        current: 0,
    }))
}

pub struct LearningManager {
    episodes: u64,
    current: u64,
}

impl LearningManager {
    fn total(&self, ctx: &dyn Context) -> u64 {
        ctx.run_info().episodes.unwrap_or(self.episodes)
    }

    /// Starts the next episode, or ends the run after the last.
    fn next(&self, ctx: &mut dyn Context) {
        if self.current < self.total(ctx) {
            ctx.send(Port::EpisodeStart, self.current as i64);
        } else {
            ctx.send(Port::RunEnd, ());
        }
    }
}

impl Module for LearningManager {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        ctx.set(Port::Episode, self.current as i64);
        self.next(ctx);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::EndOfEpisode => {
                ctx.send(Port::EpisodeEnd, self.current as i64);
                self.current += 1;
                ctx.set(Port::Episode, self.current as i64);
                self.next(ctx);
                Ok(())
            }
            other => Err(other.unhandled()),
        }
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({ "current": self.current }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        self.current = state["current"]
            .as_u64()
            .ok_or_else(|| ModuleError::new("checkpoint lacks `current`"))?;
        Ok(())
    }
}
