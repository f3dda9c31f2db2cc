//! Small utilities for scripts: `Counter`, `Constant`, `Printer`.

use skyrs_api::{
    BuildArgs, ConfigError, ConfigKey, ConfigType, ConfigValue, Context, Module, ModuleError,
    ModuleSpec, PortSpec, PortType, Value,
};

pub fn counter_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Counter",
        doc: "Counts events; publishes the count and emits `reached` when it hits `limit` (if > 0).",
        ports: vec![
            PortSpec::slot("tick", PortType::Any, "count one").required(),
            PortSpec::slot("reset", PortType::Any, "set the count to 0"),
            PortSpec::out(
                "count",
                PortType::Int,
                "events counted since the last reset",
            ),
            PortSpec::signal("reached", PortType::Int, "the count reached `limit`"),
        ],
        config: vec![ConfigKey::int(
            "limit",
            0,
            "emit `reached` at this count (0: never)",
        )],
    }
}

pub fn build_counter(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let limit = match args.config.get("limit") {
        Some(ConfigValue::Int(n)) if *n >= 0 => *n,
        _ => return Err(ConfigError::at("limit", "must be 0 or more")),
    };
    Ok(Box::new(Counter { count: 0, limit }))
}

struct Counter {
    count: i64,
    limit: i64,
}

impl Module for Counter {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        ctx.publish(2, Value::Int(self.count));
        Ok(())
    }
    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        if slot == 0 {
            self.count += 1;
            if self.count == self.limit {
                ctx.emit(3, Value::Int(self.count));
            }
        } else {
            self.count = 0;
        }
        ctx.publish(2, Value::Int(self.count));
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

pub fn constant_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Constant",
        doc: "Publishes a fixed real number (e.g. a total episode count for the progress display).",
        ports: vec![
            PortSpec::out("real", PortType::Real, "the value"),
            PortSpec::out("int", PortType::Int, "the value rounded towards zero"),
        ],
        config: vec![ConfigKey::required(
            "value",
            ConfigType::Real,
            "the value to publish",
        )],
    }
}

pub fn build_constant(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let value = args
        .config
        .get("value")
        .and_then(ConfigValue::as_f64)
        .unwrap_or(0.0);
    Ok(Box::new(Constant(value)))
}

struct Constant(f64);

impl Module for Constant {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        ctx.publish(0, Value::Real(self.0));
        ctx.publish(1, Value::Int(self.0 as i64));
        Ok(())
    }
}

pub fn printer_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Printer",
        doc: "Prints every event it receives to standard error, prefixed by `label` (for debugging a script).",
        ports: vec![PortSpec::slot("in", PortType::Any, "the events to print").required()],
        config: vec![ConfigKey::str(
            "label",
            "",
            "prefix of each line (default: the module name)",
        )],
    }
}

pub fn build_printer(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let label = match args.config.get("label") {
        Some(ConfigValue::Str(s)) if !s.is_empty() => s.clone(),
        _ => args.name.to_string(),
    };
    Ok(Box::new(Printer(label)))
}

struct Printer(String);

impl Module for Printer {
    fn on_signal(
        &mut self,
        _: usize,
        value: &Value,
        _: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        eprintln!("{}: {value:?}", self.0);
        Ok(())
    }
}
