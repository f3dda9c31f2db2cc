//! The table of module types a script can instantiate.

use crate::module::{Factory, ModuleSpec, ModuleType, SharedFactory};
use crate::port::PortKind;
use std::sync::Arc;

/// Module types by name, in registration order (which `skyrs modules` lists).
#[derive(Clone, Default)]
pub struct Registry {
    types: Vec<ModuleType>,
}

/// Why a module type was not registered.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RegisterError {
    /// The type name is already registered.
    DuplicateType(&'static str),
    /// The type declares two ports of one name and one kind: `connect` could never reach the
    /// second. (One name may be shared by ports of different kinds, e.g. a signal and an out:
    /// a connection picks the one whose kind fits.)
    DuplicatePort {
        type_name: &'static str,
        port: &'static str,
        kind: PortKind,
        /// Indices of the two ports in `ModuleSpec::ports`.
        first: usize,
        second: usize,
    },
    /// A delivery order ([`PortSpec::after`](crate::PortSpec::after)) on a port that is not a
    /// slot: only deliveries to a slot have an order.
    OrderOnNonSlot {
        type_name: &'static str,
        port: &'static str,
        kind: PortKind,
    },
    /// A delivery order naming an input the module does not have, so no provider could be
    /// found for it.
    OrderUnknownInput {
        type_name: &'static str,
        port: &'static str,
        input: &'static str,
    },
}

impl std::fmt::Display for RegisterError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RegisterError::DuplicateType(name) => {
                write!(f, "module type `{name}` is registered twice")
            }
            RegisterError::DuplicatePort {
                type_name,
                port,
                kind,
                first,
                second,
            } => write!(
                f,
                "module type `{type_name}` declares two {} ports named `{port}` (ports {first} \
                 and {second}); give each port of one kind its own name",
                kind.word()
            ),
            RegisterError::OrderOnNonSlot {
                type_name,
                port,
                kind,
            } => write!(
                f,
                "module type `{type_name}` declares a delivery order (`after`) on {} `{port}`; \
                 only a slot's deliveries have an order",
                kind.word()
            ),
            RegisterError::OrderUnknownInput {
                type_name,
                port,
                input,
            } => write!(
                f,
                "module type `{type_name}` orders slot `{port}` after a slot of the module \
                 feeding its input `{input}`, but it has no input `{input}`"
            ),
        }
    }
}

impl std::error::Error for RegisterError {}

/// Checks what the registry requires of a declaration by itself: no two ports of one name
/// and one kind; delivery orders only on slots, each naming one of the module's inputs. (That
/// the provider has the named slot depends on the agent: the graph builder checks it.)
pub fn check_spec(spec: &ModuleSpec) -> Result<(), RegisterError> {
    for (second, p) in spec.ports.iter().enumerate() {
        if let Some(first) = spec.ports[..second]
            .iter()
            .position(|q| q.name == p.name && q.kind == p.kind)
        {
            return Err(RegisterError::DuplicatePort {
                type_name: spec.type_name,
                port: p.name,
                kind: p.kind,
                first,
                second,
            });
        }
    }
    for p in spec.ports.iter().filter(|p| !p.after.is_empty()) {
        if p.kind != PortKind::Slot {
            return Err(RegisterError::OrderOnNonSlot {
                type_name: spec.type_name,
                port: p.name,
                kind: p.kind,
            });
        }
        for order in &p.after {
            if !spec
                .ports
                .iter()
                .any(|q| q.kind == PortKind::In && q.name == order.input)
            {
                return Err(RegisterError::OrderUnknownInput {
                    type_name: spec.type_name,
                    port: p.name,
                    input: order.input,
                });
            }
        }
    }
    Ok(())
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a module type. Names are unique: a plugin cannot silently replace a built-in. A
    /// declaration that [`check_spec`] refuses is not added.
    pub fn register(&mut self, spec: ModuleSpec, factory: Factory) -> Result<(), RegisterError> {
        self.register_shared(spec, Arc::new(factory))
    }

    /// As [`register`](Self::register), with a factory that carries state.
    pub fn register_shared(
        &mut self,
        spec: ModuleSpec,
        factory: SharedFactory,
    ) -> Result<(), RegisterError> {
        self.check(&spec)?;
        self.types.push(ModuleType { spec, factory });
        Ok(())
    }

    /// Whether `spec` could be registered now: its name is free and the declaration is valid.
    pub fn check(&self, spec: &ModuleSpec) -> Result<(), RegisterError> {
        if self.get(spec.type_name).is_some() {
            return Err(RegisterError::DuplicateType(spec.type_name));
        }
        check_spec(spec)
    }

    pub fn get(&self, type_name: &str) -> Option<&ModuleType> {
        self.types.iter().find(|t| t.spec.type_name == type_name)
    }

    pub fn types(&self) -> impl Iterator<Item = &ModuleType> {
        self.types.iter()
    }

    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.types.iter().map(|t| t.spec.type_name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::module::Module;
    use crate::{PortSpec, PortType};

    fn spec(ports: Vec<PortSpec>) -> ModuleSpec {
        ModuleSpec {
            type_name: "Twice",
            doc: "",
            ports,
            config: vec![],
        }
    }

    fn inert(_: &crate::BuildArgs) -> Result<Box<dyn Module>, crate::ConfigError> {
        struct Inert;
        impl Module for Inert {}
        Ok(Box::new(Inert))
    }

    #[test]
    fn two_ports_of_one_name_and_kind_are_refused() {
        let mut r = Registry::new();
        let e = r
            .register(
                spec(vec![
                    PortSpec::slot("reward", PortType::Real, ""),
                    PortSpec::signal("reward", PortType::Real, ""),
                    PortSpec::slot("reward", PortType::Int, ""),
                ]),
                inert,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "module type `Twice` declares two slot ports named `reward` (ports 0 and 2); \
             give each port of one kind its own name"
        );
        assert_eq!(r.names().count(), 0, "nothing registered");
    }

    #[test]
    fn one_name_may_serve_ports_of_different_kinds() {
        let mut r = Registry::new();
        r.register(
            spec(vec![
                PortSpec::signal("action", PortType::Int, ""),
                PortSpec::out("action", PortType::Int, ""),
                PortSpec::slot("action", PortType::Int, ""),
            ]),
            inert,
        )
        .unwrap();
        let e = r.register(spec(vec![]), inert).unwrap_err();
        assert_eq!(e, RegisterError::DuplicateType("Twice"));
    }

    #[test]
    fn a_delivery_order_goes_on_a_slot_and_names_one_of_the_inputs() {
        let mut r = Registry::new();
        let e = r
            .register(
                spec(vec![
                    PortSpec::input("observation", PortType::Real, ""),
                    PortSpec::signal("start", PortType::Int, "").after("observation", "reset"),
                ]),
                inert,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "module type `Twice` declares a delivery order (`after`) on signal `start`; only a \
             slot's deliveries have an order"
        );
        let e = r
            .register(
                spec(vec![
                    PortSpec::out("observation", PortType::Real, ""),
                    PortSpec::slot("start", PortType::Int, "").after("observation", "reset"),
                ]),
                inert,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "module type `Twice` orders slot `start` after a slot of the module feeding its \
             input `observation`, but it has no input `observation`"
        );
        assert_eq!(r.names().count(), 0, "nothing registered");
        r.register(
            spec(vec![
                PortSpec::input("observation", PortType::Real, ""),
                PortSpec::slot("start", PortType::Int, "").after("observation", "reset"),
            ]),
            inert,
        )
        .unwrap();
    }
}
