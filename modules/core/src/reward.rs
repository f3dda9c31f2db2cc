//! `RewardAccumulator`: the sum of rewards since the last reset (an episode's return).

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleError, ModuleSpec, PortContext, Ports, Value,
    expect,
};

#[derive(Ports)]
enum Port {
    /// a reward to add
    #[port(slot, Real, required)]
    Reward,
    /// start a new sum (e.g. on episode_start)
    #[port(slot, Any)]
    Reset,
    /// sum of rewards since the last reset
    #[port(out, Real)]
    Sum,
    /// number of rewards since the last reset
    #[port(out, Int)]
    Count,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, ()>(
        "RewardAccumulator",
        "Sums rewards between resets: connect the task's reward and the manager's episode_start.",
    )
}

pub fn build(_: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    Ok(Box::new(RewardAccumulator::default()))
}

#[derive(Default)]
pub struct RewardAccumulator {
    sum: f64,
    count: i64,
    /// Read once in `start`: skip publishing what nobody reads.
    publish_count: bool,
}

impl RewardAccumulator {
    fn publish(&self, ctx: &mut dyn Context) {
        ctx.set(Port::Sum, self.sum);
        if self.publish_count {
            ctx.set(Port::Count, self.count);
        }
    }
}

impl Module for RewardAccumulator {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        self.publish_count = ctx.is_linked(Port::Count);
        self.publish(ctx);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::Reward => {
                let reward: f64 = expect(Port::Reward, value)?;
                self.sum += reward;
                self.count += 1;
            }
            Port::Reset => {
                self.sum = 0.0;
                self.count = 0;
            }
            other => return Err(other.unhandled()),
        }
        self.publish(ctx);
        Ok(())
    }
}
