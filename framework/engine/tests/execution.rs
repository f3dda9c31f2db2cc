//! The execution semantics of DESIGN §4, case by case: each test wires small modules that log
//! what they do and checks the order of effects.

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleError, ModuleSpec, PortSpec, PortType, Registry,
    RunInfo, Value,
};
use skyrs_framework::{LoadOptions, NoPlugins, Outcome, load_agent_text};
use std::cell::RefCell;
use std::path::Path;

thread_local! {
    static LOG: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

fn log(line: impl Into<String>) {
    LOG.with(|l| l.borrow_mut().push(line.into()));
}

fn take_log() -> Vec<String> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

/// A module type defined by closures-free functions, for compact test modules.
struct Scripted {
    name: String,
    on_start: fn(&mut Scripted, &mut dyn Context),
    on_signal: fn(&mut Scripted, usize, &Value, &mut dyn Context) -> Result<(), ModuleError>,
    on_call: fn(&mut Scripted, usize, &Value, &mut dyn Context) -> Result<Value, ModuleError>,
    counter: i64,
}

impl Module for Scripted {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        (self.on_start)(self, ctx);
        Ok(())
    }
    fn on_signal(
        &mut self,
        slot: usize,
        v: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        (self.on_signal)(self, slot, v, ctx)
    }
    fn call(
        &mut self,
        port: usize,
        arg: &Value,
        ctx: &mut dyn Context,
    ) -> Result<Value, ModuleError> {
        (self.on_call)(self, port, arg, ctx)
    }
}

fn no_start(_: &mut Scripted, _: &mut dyn Context) {}
fn no_signal(
    _: &mut Scripted,
    _: usize,
    _: &Value,
    _: &mut dyn Context,
) -> Result<(), ModuleError> {
    Ok(())
}
fn no_call(
    _: &mut Scripted,
    _: usize,
    _: &Value,
    _: &mut dyn Context,
) -> Result<Value, ModuleError> {
    Err(ModuleError::new("no function"))
}

fn scripted(args: &BuildArgs) -> Scripted {
    Scripted {
        name: args.name.to_string(),
        on_start: no_start,
        on_signal: no_signal,
        on_call: no_call,
        counter: 0,
    }
}

fn run(registry: &mut Registry, script: &str) -> Result<Outcome, String> {
    take_log();
    let agent = load_agent_text(
        Path::new("test.agent"),
        script,
        registry,
        &mut NoPlugins,
        &LoadOptions::default(),
    )
    .map_err(|f| f.render())?;
    agent
        .into_runtime(RunInfo::default())
        .run()
        .map_err(|e| e.to_string())
}

// --- Case 1: a learner, mid-slot, calls the FA's `select`; the FA reads the learner's episode.

fn learner_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Learner",
        doc: "calls select mid-slot",
        ports: vec![
            PortSpec::slot("state", PortType::Int, ""),
            PortSpec::fn_in("select", PortType::Int, PortType::Int, ""),
            PortSpec::out("episode", PortType::Int, ""),
            PortSpec::signal("action", PortType::Int, ""),
        ],
        config: vec![],
    }
}

fn build_learner(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_start = |_, ctx| ctx.publish(2, Value::Int(7));
    m.on_signal = |m, _, v, ctx| {
        log(format!("{}: state {v:?}, calling select", m.name));
        let a = ctx.call(1, v)?;
        log(format!(
            "{}: select returned {a:?}, emitting action",
            m.name
        ));
        ctx.emit(3, a);
        Ok(())
    };
    Ok(Box::new(m))
}

fn fa_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Fa",
        doc: "select reads the learner's episode back",
        ports: vec![
            PortSpec::fn_out("select", PortType::Int, PortType::Int, ""),
            PortSpec::input("episode", PortType::Int, ""),
        ],
        config: vec![],
    }
}

fn build_fa(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_call = |_, _, arg, ctx| {
        let episode = ctx.input(1).and_then(Value::as_int).unwrap_or(-1);
        log(format!("fa: select({arg:?}) sees episode {episode}"));
        Ok(Value::Int(arg.as_int().unwrap() * 100 + episode))
    };
    Ok(Box::new(m))
}

fn source_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Source",
        doc: "emits `go` at start",
        ports: vec![
            PortSpec::signal("go", PortType::Int, ""),
            PortSpec::slot("sink", PortType::Int, ""),
        ],
        config: vec![],
    }
}

fn build_source(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_start = |_, ctx| ctx.emit(0, Value::Int(3));
    m.on_signal = |_, _, v, _| {
        log(format!("source: got {v:?}"));
        Ok(())
    };
    Ok(Box::new(m))
}

fn registry() -> Registry {
    let mut r = Registry::new();
    r.register(learner_spec(), build_learner).unwrap();
    r.register(fa_spec(), build_fa).unwrap();
    r.register(source_spec(), build_source).unwrap();
    r.register(manager_spec(), build_manager).unwrap();
    r.register(task_spec(), build_task).unwrap();
    r.register(root_spec(), build_root).unwrap();
    r.register(lower_spec(), build_lower).unwrap();
    r
}

#[test]
fn a_learner_mid_slot_calls_the_fa_which_reads_the_learner_back() {
    let out = run(
        &mut registry(),
        "module Source src\nmodule Learner lrn\nmodule Fa fa\n\
         connect src.go, lrn.state\nconnect fa.select, lrn.select\n\
         connect lrn.episode, fa.episode\nconnect lrn.action, src.sink\n",
    );
    assert_eq!(out, Ok(Outcome::Completed));
    assert_eq!(
        take_log(),
        [
            "lrn: state 3, calling select",
            "fa: select(3) sees episode 7",
            "lrn: select returned 307, emitting action",
            "source: got 307",
        ]
    );
}

// --- Case 2: the manager starts the next episode from inside the end-of-episode chain.

fn manager_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Mgr",
        doc: "two episodes",
        ports: vec![
            PortSpec::signal("episode_start", PortType::Int, ""),
            PortSpec::signal("episode_end", PortType::Int, ""),
            PortSpec::slot("end", PortType::Unit, ""),
        ],
        config: vec![],
    }
}

fn build_manager(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_start = |_, ctx| ctx.emit(0, Value::Int(0));
    m.on_signal = |m, _, _, ctx| {
        log(format!("mgr: end of episode {}", m.counter));
        ctx.emit(1, Value::Int(m.counter));
        m.counter += 1;
        if m.counter < 2 {
            ctx.emit(0, Value::Int(m.counter));
        }
        Ok(())
    };
    Ok(Box::new(m))
}

fn task_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Task",
        doc: "ends each episode at once",
        ports: vec![
            PortSpec::slot("episode_start", PortType::Int, ""),
            PortSpec::slot("episode_end", PortType::Int, ""),
            PortSpec::signal("end", PortType::Unit, ""),
        ],
        config: vec![],
    }
}

fn build_task(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_signal = |m, slot, v, ctx| {
        if slot == 0 {
            log(format!("{}: start {v:?}", m.name));
            ctx.emit(2, Value::Unit);
        } else {
            log(format!("{}: episode_end {v:?}", m.name));
        }
        Ok(())
    };
    Ok(Box::new(m))
}

#[test]
fn the_next_episode_starts_after_every_end_of_episode_handler() {
    let out = run(
        &mut registry(),
        "module Mgr mgr\nmodule Task task\nmodule Task logger\n\
         connect mgr.episode_start, task.episode_start\nconnect task.end, mgr.end\n\
         connect mgr.episode_end, task.episode_end\nconnect mgr.episode_end, logger.episode_end\n",
    );
    assert_eq!(out, Ok(Outcome::Completed));
    assert_eq!(
        take_log(),
        [
            "task: start 0",
            "mgr: end of episode 0",
            // Both episode_end handlers, in connection order, before episode 1 starts.
            "task: episode_end 0",
            "logger: episode_end 0",
            "task: start 1",
            "mgr: end of episode 1",
            "task: episode_end 1",
            "logger: episode_end 1",
        ]
    );
}

// --- Case 3: HRL — a lower module's finish reaches the root, which updates the same lower.

fn root_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Root",
        doc: "updates the lower module that finished",
        ports: vec![
            PortSpec::slot("finished", PortType::Int, ""),
            PortSpec::signal("update", PortType::Int, ""),
        ],
        config: vec![],
    }
}

fn build_root(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_signal = |_, _, v, ctx| {
        log(format!("root: lower finished {v:?}, sending update"));
        ctx.emit(1, v.clone());
        Ok(())
    };
    Ok(Box::new(m))
}

fn lower_spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "Lower",
        doc: "finishes its action at start",
        ports: vec![
            PortSpec::slot("update", PortType::Int, ""),
            PortSpec::signal("finished", PortType::Int, ""),
        ],
        config: vec![],
    }
}

fn build_lower(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let mut m = scripted(args);
    m.on_start = |m, ctx| {
        log(format!("{}: finishing action", m.name));
        ctx.emit(1, Value::Int(5));
        log(format!("{}: still in its handler", m.name));
    };
    m.on_signal = |m, _, v, _| {
        log(format!("{}: update {v:?}", m.name));
        Ok(())
    };
    Ok(Box::new(m))
}

#[test]
fn an_update_sent_back_to_the_emitting_lower_module_runs_after_its_handler() {
    let out = run(
        &mut registry(),
        "module Lower low\nmodule Root root\n\
         connect low.finished, root.finished\nconnect root.update, low.update\n",
    );
    assert_eq!(out, Ok(Outcome::Completed));
    assert_eq!(
        take_log(),
        [
            "low: finishing action",
            "low: still in its handler",
            "root: lower finished 5, sending update",
            "low: update 5",
        ]
    );
}

#[test]
fn function_call_cycles_are_rejected_with_both_modules_named() {
    let err = run(
        &mut registry(),
        "module Fa a\nmodule Learner b\nmodule Learner c\nconnect a.select, b.select\n",
    );
    assert!(err.is_ok(), "a single call is fine: {err:?}");
    // Two Fa-like providers calling each other: build a cycle with two learners and two fas is
    // impossible with these ports, so check through the shared call graph with a self-call.
    let mut r = Registry::new();
    r.register(
        ModuleSpec {
            type_name: "Both",
            doc: "calls and provides",
            ports: vec![
                PortSpec::fn_out("f", PortType::Int, PortType::Int, ""),
                PortSpec::fn_in("g", PortType::Int, PortType::Int, ""),
            ],
            config: vec![],
        },
        |a| Ok(Box::new(scripted(a))),
    )
    .unwrap();
    let err = run(
        &mut r,
        "module Both x\nmodule Both y\nconnect x.f, y.g\nconnect y.f, x.g\n",
    )
    .unwrap_err();
    assert!(
        err.contains("function calls form a cycle: x -> y -> x"),
        "{err}"
    );
    assert!(err.contains("test.agent:3:1"), "{err}");
}

// --- Case 4: a slot declared `after` its provider's reset: the check's reading of the script
// is the executor's, so an agent it accepts delivers the reset first.

fn resettable_registry() -> Registry {
    let mut r = registry();
    r.register(
        ModuleSpec {
            type_name: "Sim",
            doc: "publishes 9 at start, 0 on reset",
            ports: vec![
                PortSpec::slot("reset", PortType::Int, ""),
                PortSpec::out("obs", PortType::Int, ""),
            ],
            config: vec![],
        },
        |a| {
            let mut m = scripted(a);
            m.on_start = |_, ctx| ctx.publish(1, Value::Int(9));
            m.on_signal = |_, _, _, ctx| {
                log("sim: reset");
                ctx.publish(1, Value::Int(0));
                Ok(())
            };
            Ok(Box::new(m))
        },
    )
    .unwrap();
    r.register(
        ModuleSpec {
            type_name: "Reader",
            doc: "reads obs when it starts",
            ports: vec![
                PortSpec::slot("start", PortType::Int, "").after("obs", "reset"),
                PortSpec::input("obs", PortType::Int, ""),
            ],
            config: vec![],
        },
        |a| {
            let mut m = scripted(a);
            m.on_signal = |_, _, _, ctx| {
                let obs = ctx.input(1).and_then(Value::as_int).unwrap_or(-1);
                log(format!("reader: obs {obs}"));
                Ok(())
            };
            Ok(Box::new(m))
        },
    )
    .unwrap();
    r
}

#[test]
fn an_accepted_delivery_order_is_the_order_the_slots_run_in() {
    let wiring = |first: &str, second: &str| {
        format!(
            "module Source src\nmodule Sim sim\nmodule Reader rdr\nconnect sim.obs, rdr.obs\n\
             connect src.go, {first}\nconnect src.go, {second}\n"
        )
    };
    let out = run(
        &mut resettable_registry(),
        &wiring("sim.reset", "rdr.start"),
    );
    assert_eq!(out, Ok(Outcome::Completed));
    assert_eq!(take_log(), ["sim: reset", "reader: obs 0"]);
    let err = run(
        &mut resettable_registry(),
        &wiring("rdr.start", "sim.reset"),
    )
    .unwrap_err();
    assert!(
        err.contains("`src.go` reaches `rdr.start` before `sim.reset`"),
        "{err}"
    );
    assert!(err.contains("test.agent:5:1"), "{err}");
    assert!(take_log().is_empty(), "refused before any module ran");
}

#[test]
fn a_failing_handler_names_module_and_port_and_still_finishes() {
    let mut r = registry();
    r.register(
        ModuleSpec {
            type_name: "Failing",
            doc: "fails on every event",
            ports: vec![PortSpec::slot("in", PortType::Int, "")],
            config: vec![],
        },
        |a| {
            let mut m = scripted(a);
            m.on_signal = |_, _, _, _| Err(ModuleError::new("boom"));
            Ok(Box::new(m))
        },
    )
    .unwrap();
    let err = run(
        &mut r,
        "module Source s\nmodule Failing f\nconnect s.go, f.in\n",
    )
    .unwrap_err();
    assert_eq!(err, "module `f` failed in `in`: boom");
}

// --- Port misuse: the context checks every index, kind and value type, in every build.

type SignalFn = fn(&mut Scripted, usize, &Value, &mut dyn Context) -> Result<(), ModuleError>;
type CallFn = fn(&mut Scripted, usize, &Value, &mut dyn Context) -> Result<Value, ModuleError>;

/// `Source` and `Learner` of the cases above, with `Sloppy` (one slot, `in`, whose handler
/// makes the mistake of the test) and `BadFa` (an `Fa` whose `select` makes one).
fn misuse_registry(sloppy: SignalFn, bad_fa: CallFn) -> Registry {
    // Factories are plain functions: this test's handlers reach them through here.
    thread_local! {
        static HANDLERS: RefCell<Option<(SignalFn, CallFn)>> = const { RefCell::new(None) };
    }
    HANDLERS.with(|h| *h.borrow_mut() = Some((sloppy, bad_fa)));
    let mut r = registry();
    r.register(
        ModuleSpec {
            type_name: "Sloppy",
            doc: "misuses a port in its slot",
            ports: vec![PortSpec::slot("in", PortType::Int, "")],
            config: vec![],
        },
        |a| {
            let mut m = scripted(a);
            m.on_signal = HANDLERS.with(|h| h.borrow().expect("set").0);
            Ok(Box::new(m))
        },
    )
    .unwrap();
    r.register(
        ModuleSpec {
            type_name: "BadFa",
            ..fa_spec()
        },
        |a| {
            let mut m = scripted(a);
            m.on_call = HANDLERS.with(|h| h.borrow().expect("set").1);
            Ok(Box::new(m))
        },
    )
    .unwrap();
    r
}

#[test]
fn a_port_index_past_the_modules_own_ports_is_a_run_error_not_a_write_elsewhere() {
    // Port 1 of `p` would be port 0 of `t` (the next module) in the global table.
    let mut r = misuse_registry(
        |_, _, _, ctx| {
            ctx.publish(1, Value::Int(1));
            Ok(())
        },
        no_call,
    );
    let err = run(
        &mut r,
        "module Source s\nmodule Sloppy p\nmodule Source t\nconnect s.go, p.in\n",
    )
    .unwrap_err();
    assert_eq!(
        err,
        "module `p` failed in `in`: `publish` on port 1, but the module has one port (0)"
    );
    for (mistake, says) in [
        (
            (|_, _, _, ctx| {
                ctx.emit(usize::MAX, Value::Unit);
                Ok(())
            }) as SignalFn,
            format!(
                "`emit` on port {}, but the module has one port (0)",
                usize::MAX
            ),
        ),
        (
            |_, _, _, ctx| {
                ctx.emit(0, Value::Int(1));
                Ok(())
            },
            "`emit` on port 0 (`in`), which is a slot; `emit` takes a signal".into(),
        ),
        (
            |_, _, _, ctx| {
                // The handler's own error comes second to the misuse that caused it.
                ctx.call(0, &Value::Unit)?;
                Ok(())
            },
            "`call` on port 0 (`in`), which is a slot; `call` takes a fn-in".into(),
        ),
    ] {
        let mut r = misuse_registry(mistake, no_call);
        let err = run(
            &mut r,
            "module Source s\nmodule Sloppy p\nconnect s.go, p.in\n",
        )
        .unwrap_err();
        assert_eq!(err, format!("module `p` failed in `in`: {says}"));
    }
}

#[test]
fn a_misuse_inside_a_called_function_names_the_callee_and_its_function() {
    let script = "module Source src\nmodule Learner lrn\nmodule BadFa fa\n\
                  connect src.go, lrn.state\nconnect fa.select, lrn.select\n\
                  connect lrn.action, src.sink\n";
    let mut r = misuse_registry(no_signal, |_, _, _, ctx| {
        ctx.emit(7, Value::Int(0));
        Ok(Value::Int(0))
    });
    assert_eq!(
        run(&mut r, script).unwrap_err(),
        "module `fa` failed in `select`: `emit` on port 7, but the module has 2 ports (0 to 1)"
    );
    // A result of another type than the function declares.
    let mut r = misuse_registry(no_signal, |_, _, _, _| Ok(Value::Real(0.5)));
    assert_eq!(
        run(&mut r, script).unwrap_err(),
        "module `fa` failed in `select`: fn-out `select` returned `f64`, but it returns `i64`"
    );
    // A value of another type than the port declares, and reading a port that is not an input.
    let mut r = misuse_registry(no_signal, |_, _, _, ctx| {
        let _ = ctx.input(0);
        Ok(Value::Int(0))
    });
    assert_eq!(
        run(&mut r, script).unwrap_err(),
        "module `fa` failed in `select`: `input` on port 0 (`select`), which is a fn-out; `input` takes an in"
    );
}

/// A call the builder would reject (a module calling its own function), put into the graph by
/// hand: the executor still keeps the running module out of reach, and the re-entrant call
/// ends the run although the caller ignores its failure.
#[test]
fn a_re_entrant_call_ends_the_run_even_if_the_caller_ignores_it() {
    use skyrs_framework::Runtime;
    use skyrs_framework::graph::Edge;
    use skyrs_framework::runtime::{Plan, RuntimeError};
    let mut r = Registry::new();
    r.register(
        ModuleSpec {
            type_name: "Both",
            doc: "calls and provides",
            ports: vec![
                PortSpec::fn_out("f", PortType::Int, PortType::Int, ""),
                PortSpec::fn_in("g", PortType::Int, PortType::Int, ""),
            ],
            config: vec![],
        },
        |a| {
            let mut m = scripted(a);
            m.on_start = |_, ctx| {
                let _ = ctx.call(1, &Value::Int(0));
            };
            Ok(Box::new(m))
        },
    )
    .unwrap();
    let mut agent = load_agent_text(
        Path::new("test.agent"),
        "module Both x\n",
        &mut r,
        &mut NoPlugins,
        &LoadOptions::default(),
    )
    .map_err(|f| f.render())
    .unwrap();
    let g = &mut agent.graph;
    let x = g.node_by_name("x").unwrap();
    let span = g.graph[x].span;
    g.graph.add_edge(
        x,
        x,
        Edge {
            from_port: 0,
            to_port: 1,
            span,
        },
    );
    let plan = Plan::new(&agent.graph);
    let err = Runtime::new(plan, agent.instances, RunInfo::default())
        .run()
        .unwrap_err();
    assert!(
        matches!(&err, RuntimeError::ReEntrant { module, port, callee }
            if module == "x" && port == "start" && callee == "x.f"),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "module `x` failed in `start`: re-entrant call into `x.f` while it is running"
    );
}
