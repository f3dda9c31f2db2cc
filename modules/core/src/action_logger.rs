//! `ActionLogger`: one CSV line per `row` event with the current values of chosen outputs,
//! e.g. state, action and reward of every decision.

use crate::csv_file::CsvFile;
use skyrs_api::{
    BuildArgs, ConfigError, ConfigKey, ConfigType, ConfigValue, Context, Module, ModuleError,
    ModuleSpec, PortSpec, PortType, Value,
};

const ROW: usize = 0;
const COLUMNS: usize = 1;
const EPISODE: usize = 2;

pub fn spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "ActionLogger",
        doc: "Writes a CSV line per `row` event: the episode (if connected) and the value of every output connected to `columns`, in connection order.",
        ports: vec![
            PortSpec::slot(
                "row",
                PortType::Any,
                "write a line now (e.g. on the learner's action signal)",
            )
            .required(),
            PortSpec::input(
                "columns",
                PortType::Any,
                "values to write; connect as many outputs as needed",
            )
            .max_connections(None),
            PortSpec::input(
                "episode",
                PortType::Int,
                "the episode number, written first",
            ),
        ],
        config: vec![
            ConfigKey::str("file", "actions.csv", "file name inside the run directory"),
            ConfigKey::new(
                "names",
                ConfigType::StrList,
                ConfigValue::List(vec![]),
                "column names, one per connected column (default col1, col2, ...)",
            ),
        ],
    }
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    #[derive(serde::Deserialize)]
    struct Cfg {
        file: String,
        names: Vec<String>,
    }
    let cfg: Cfg = args.config.deserialize()?;
    skyrs_api::check_run_file_name(&cfg.file).map_err(|e| ConfigError::at("file", e))?;
    Ok(Box::new(ActionLogger {
        file: cfg.file,
        names: cfg.names,
        csv: None,
        resume_len: None,
    }))
}

pub struct ActionLogger {
    file: String,
    names: Vec<String>,
    csv: Option<CsvFile>,
    /// The file's length at the checkpoint this run resumes from.
    resume_len: Option<u64>,
}

impl Module for ActionLogger {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        let n = ctx.connections(COLUMNS);
        if !self.names.is_empty() && self.names.len() != n {
            return Err(ModuleError::new(format!(
                "{} column names for {n} connected columns",
                self.names.len()
            )));
        }
        let Some(dir) = ctx.out_dir() else {
            return Ok(());
        };
        let path = dir.join(&self.file);
        if let Some(len) = self.resume_len {
            self.csv = Some(CsvFile::resume(&path, len)?);
            return Ok(());
        }
        let mut csv = CsvFile::create(&path)?;
        let line = csv.line();
        let mut header: Vec<String> = Vec::new();
        if ctx.is_connected(EPISODE) {
            header.push("episode".into());
        }
        for i in 0..n {
            header.push(
                self.names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("col{}", i + 1)),
            );
        }
        line.push_str(&header.join(","));
        csv.write_line()?;
        self.csv = Some(csv);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        debug_assert_eq!(slot, ROW);
        let Some(csv) = &mut self.csv else {
            return Ok(());
        };
        let line = csv.line();
        let mut first = true;
        if let Some(ep) = ctx.input(EPISODE) {
            ep.write_field(line);
            first = false;
        }
        for i in 0..ctx.connections(COLUMNS) {
            if !first {
                line.push(',');
            }
            first = false;
            if let Some(v) = ctx.input_at(COLUMNS, i) {
                v.write_field(line);
            }
        }
        csv.write_line()
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        let len = self.csv.as_ref().map(CsvFile::len)?;
        Some(serde_json::json!({ "bytes": len }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        self.resume_len = crate::csv_file::checkpointed_len(state)?;
        Ok(())
    }
}
