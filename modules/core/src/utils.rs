//! Small utilities for scripts: `Counter`, `Constant`, `Printer`.

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    Ports, Value,
};

#[derive(Ports)]
enum CounterPort {
    /// count one
    #[port(slot, Any, required)]
    Tick,
    /// set the count to 0
    #[port(slot, Any)]
    Reset,
    /// events counted since the last reset
    #[port(out, Int)]
    Count,
    /// the count reached `limit`
    #[port(signal, Int)]
    Reached,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct CounterCfg {
    /// emit `reached` at this count (0: never)
    #[config(default = 0)]
    limit: i64,
}

pub fn counter_spec() -> ModuleSpec {
    ModuleSpec::declare::<CounterPort, CounterCfg>(
        "Counter",
        "Counts events; publishes the count and emits `reached` when it hits `limit` (if > 0).",
    )
}

pub fn build_counter(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = CounterCfg::from_config(args.config)?;
    if cfg.limit < 0 {
        return Err(ConfigError::at("limit", "must be 0 or more"));
    }
    Ok(Box::new(Counter {
        count: 0,
        limit: cfg.limit,
    }))
}

struct Counter {
    count: i64,
    limit: i64,
}

impl Module for Counter {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        ctx.set(CounterPort::Count, self.count);
        Ok(())
    }
    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match CounterPort::of(slot)? {
            CounterPort::Tick => {
                self.count += 1;
                if self.count == self.limit {
                    ctx.send(CounterPort::Reached, self.count);
                }
            }
            CounterPort::Reset => self.count = 0,
            other => return Err(other.unhandled()),
        }
        ctx.set(CounterPort::Count, self.count);
        Ok(())
    }
    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({ "count": self.count }))
    }
    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        self.count = state["count"].as_i64().ok_or_else(|| {
            ModuleError::new(format!(
                "bad checkpoint: `count` is {}, not an integer",
                state["count"]
            ))
        })?;
        Ok(())
    }
}

#[derive(Ports)]
enum ConstantPort {
    /// the value
    #[port(out, Real)]
    Real,
    /// the value rounded towards zero
    #[port(out, Int)]
    Int,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct ConstantCfg {
    /// the value to publish
    value: f64,
}

pub fn constant_spec() -> ModuleSpec {
    ModuleSpec::declare::<ConstantPort, ConstantCfg>(
        "Constant",
        "Publishes a fixed real number (e.g. a total episode count for the progress display).",
    )
}

pub fn build_constant(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = ConstantCfg::from_config(args.config)?;
    Ok(Box::new(Constant(cfg.value)))
}

struct Constant(f64);

impl Module for Constant {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        ctx.set(ConstantPort::Real, self.0);
        ctx.set(ConstantPort::Int, self.0 as i64);
        Ok(())
    }
}

#[derive(Ports)]
enum PrinterPort {
    /// the events to print
    #[port(slot, Any, required)]
    In,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct PrinterCfg {
    /// prefix of each line (default: the module name)
    #[config(default = "")]
    label: String,
}

pub fn printer_spec() -> ModuleSpec {
    ModuleSpec::declare::<PrinterPort, PrinterCfg>(
        "Printer",
        "Prints every event it receives to standard error, prefixed by `label` (for debugging a script).",
    )
}

pub fn build_printer(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = PrinterCfg::from_config(args.config)?;
    let label = if cfg.label.is_empty() {
        args.name.to_string()
    } else {
        cfg.label
    };
    Ok(Box::new(Printer(label)))
}

struct Printer(String);

impl Module for Printer {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        _: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        debug_assert_eq!(slot, PrinterPort::In.index());
        eprintln!("{}: {value:?}", self.0);
        Ok(())
    }
}
