//! The two files a run leaves for later runs, both versioned JSON (docs/reliability.md):
//!
//! - `checkpoint.json` (`skyrs-checkpoint`): every module's `save_state` at an episode boundary,
//!   what `skyrs run --resume` restores.
//! - `params.json` (`skyrs-params`): every learning module's `save_params`, what `--load`
//!   restores.
//!
//! Both map instance names to what the module saved. Numbers round-trip exactly: floats are
//! written in their shortest exact form and read back with serde_json's `float_roundtrip`.

use super::executor::Runtime;
use skyrs_api::Module;
use std::collections::BTreeMap;

pub const CHECKPOINT_FORMAT: &str = "skyrs-checkpoint";
pub const CHECKPOINT_VERSION: u64 = 1;
pub const PARAMS_FORMAT: &str = "skyrs-params";
pub const PARAMS_VERSION: u64 = 1;

/// A whole run's state at an episode boundary.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Episodes finished; the resumed run starts with this episode.
    pub episode: u64,
    /// `save_state` of every module that has state, by instance name.
    pub modules: BTreeMap<String, serde_json::Value>,
}

impl Checkpoint {
    /// Asks every module for its state.
    pub fn capture<'a>(
        episode: u64,
        modules: impl Iterator<Item = (&'a str, &'a dyn Module)>,
    ) -> Self {
        Self {
            episode,
            modules: modules
                .filter_map(|(name, m)| m.save_state().map(|s| (name.to_string(), s)))
                .collect(),
        }
    }

    pub fn to_json(&self) -> String {
        // Serialised from borrowed fields, not a `json!` document, which would first copy every
        // module's state (tens of MB for fitted Q iteration's stored episodes). The fields are
        // in the sorted order `json!` wrote them in, so the bytes are the same.
        #[derive(serde::Serialize)]
        struct Doc<'a> {
            episode: u64,
            format: &'a str,
            modules: &'a BTreeMap<String, serde_json::Value>,
            skyrs_version: &'a str,
            version: u64,
        }
        let doc = Doc {
            episode: self.episode,
            format: CHECKPOINT_FORMAT,
            modules: &self.modules,
            skyrs_version: env!("CARGO_PKG_VERSION"),
            version: CHECKPOINT_VERSION,
        };
        serde_json::to_string(&doc).expect("JSON values serialise") + "\n"
    }

    pub fn from_json(text: &str) -> Result<Self, String> {
        let mut doc = parse_versioned(text, CHECKPOINT_FORMAT, CHECKPOINT_VERSION)?;
        let episode = doc["episode"]
            .as_u64()
            .ok_or("the checkpoint has no `episode` number")?;
        Ok(Self {
            episode,
            modules: take_modules(&mut doc)?,
        })
    }

    /// Restores every module's state (call before `run`). Every module that saves state must be
    /// in the checkpoint and every saved module in the runtime: anything else means the agent is
    /// not the one that wrote the checkpoint.
    pub fn restore(&self, runtime: &mut Runtime) -> Result<(), String> {
        let names: Vec<String> = runtime.modules().map(|(n, _)| n.to_string()).collect();
        for name in self.modules.keys() {
            if !names.contains(name) {
                return Err(format!(
                    "the checkpoint has state for module `{name}`, which the agent does not declare (modules: {})",
                    names.join(", ")
                ));
            }
        }
        for (name, module) in runtime.modules_mut() {
            match self.modules.get(name) {
                Some(state) => module
                    .load_state(state)
                    .map_err(|e| format!("cannot restore module `{name}`: {e}"))?,
                None if module.save_state().is_some() => {
                    return Err(format!("the checkpoint has no state for module `{name}`"));
                }
                None => {}
            }
        }
        Ok(())
    }
}

/// Learned parameters of every learning module.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Params {
    pub modules: BTreeMap<String, serde_json::Value>,
}

impl Params {
    pub fn capture<'a>(modules: impl Iterator<Item = (&'a str, &'a dyn Module)>) -> Self {
        Self {
            modules: modules
                .filter_map(|(name, m)| m.save_params().map(|p| (name.to_string(), p)))
                .collect(),
        }
    }

    pub fn to_json(&self) -> String {
        // As `Checkpoint::to_json`: borrowed, in `json!`'s sorted key order.
        #[derive(serde::Serialize)]
        struct Doc<'a> {
            format: &'a str,
            modules: &'a BTreeMap<String, serde_json::Value>,
            version: u64,
        }
        let doc = Doc {
            format: PARAMS_FORMAT,
            modules: &self.modules,
            version: PARAMS_VERSION,
        };
        serde_json::to_string(&doc).expect("JSON values serialise") + "\n"
    }

    pub fn from_json(text: &str) -> Result<Self, String> {
        let mut doc = parse_versioned(text, PARAMS_FORMAT, PARAMS_VERSION)?;
        Ok(Self {
            modules: take_modules(&mut doc)?,
        })
    }

    /// Loads the parameters of every module named in the file; returns the learning modules
    /// the file has nothing for (they start from their configured initial values).
    pub fn restore(&self, runtime: &mut Runtime) -> Result<Vec<String>, String> {
        let names: Vec<String> = runtime.modules().map(|(n, _)| n.to_string()).collect();
        for name in self.modules.keys() {
            if !names.contains(name) {
                return Err(format!(
                    "the parameters are for module `{name}`, which the agent does not declare (modules: {})",
                    names.join(", ")
                ));
            }
        }
        let mut missing = Vec::new();
        for (name, module) in runtime.modules_mut() {
            match self.modules.get(name) {
                Some(p) => module
                    .load_params(p)
                    .map_err(|e| format!("cannot load parameters of module `{name}`: {e}"))?,
                None if module.save_params().is_some() => missing.push(name.to_string()),
                None => {}
            }
        }
        Ok(missing)
    }

    /// The first module whose parameters hold a non-finite number. JSON has no NaN or infinity:
    /// serde_json writes them as `null`, so a `null` anywhere in learned parameters (which are
    /// numbers) is taken as one.
    pub fn first_non_finite(&self) -> Option<&str> {
        fn has_null(v: &serde_json::Value) -> bool {
            match v {
                serde_json::Value::Null => true,
                serde_json::Value::Array(a) => a.iter().any(has_null),
                serde_json::Value::Object(o) => o.values().any(has_null),
                _ => false,
            }
        }
        self.modules
            .iter()
            .find(|(_, p)| has_null(p))
            .map(|(n, _)| n.as_str())
    }
}

fn parse_versioned(text: &str, format: &str, version: u64) -> Result<serde_json::Value, String> {
    let doc: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    match doc["format"].as_str() {
        Some(f) if f == format => {}
        Some(f) => return Err(format!("the file is a `{f}` file, not `{format}`")),
        None => return Err(format!("the file has no `format` (expected `{format}`)")),
    }
    match doc["version"].as_u64() {
        Some(v) if v == version => Ok(doc),
        Some(v) => Err(format!(
            "`{format}` version {v} is not supported (this skyrs reads version {version})"
        )),
        None => Err("the file has no `version`".into()),
    }
}

/// The `modules` object of a parsed file, moved out of it (not copied).
fn take_modules(
    doc: &mut serde_json::Value,
) -> Result<BTreeMap<String, serde_json::Value>, String> {
    match doc.as_object_mut().and_then(|o| o.remove("modules")) {
        Some(serde_json::Value::Object(obj)) => Ok(obj.into_iter().collect()),
        _ => Err("the file has no `modules` object".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_bit_for_bit() {
        // Numbers whose shortest decimal form needs all 17 digits and careful parsing.
        let xs = [
            0.1 + 0.2,
            1.0 / 3.0,
            -2.2250738585072014e-308,
            5e-324,
            0.9f64.powi(37),
            -0.0,
        ];
        let mut p = Params::default();
        p.modules.insert("m".into(), serde_json::json!({ "x": xs }));
        let back = Params::from_json(&p.to_json()).unwrap();
        let ys: Vec<f64> = serde_json::from_value(back.modules["m"]["x"].clone()).unwrap();
        for (x, y) in xs.iter().zip(&ys) {
            assert_eq!(x.to_bits(), y.to_bits(), "{x} came back as {y}");
        }
    }

    #[test]
    fn nan_in_parameters_is_found() {
        let mut p = Params::default();
        p.modules
            .insert("ok".into(), serde_json::json!({ "q": [1.0, 2.0] }));
        p.modules
            .insert("bad".into(), serde_json::json!({ "q": [1.0, f64::NAN] }));
        assert_eq!(p.first_non_finite(), Some("bad"));
    }

    #[test]
    fn wrong_format_and_version_are_named() {
        let e = Checkpoint::from_json(r#"{"format":"skyrs-params","version":1,"modules":{}}"#)
            .unwrap_err();
        assert!(e.contains("skyrs-params"), "{e}");
        let e =
            Params::from_json(r#"{"format":"skyrs-params","version":9,"modules":{}}"#).unwrap_err();
        assert!(e.contains("version 9"), "{e}");
    }
}
