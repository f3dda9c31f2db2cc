//! An FA without `features` takes them from the basis its learner reads: the size check binds
//! them through the connections (basis → learner → FA, and on through a structured FA to its
//! sub-FAs) and the FA allocates its parameters before the run; nothing fixing them, or a
//! given number that disagrees, is refused.

use skyrs_api::{Dim, Module, Registry};
use skyrs_framework::{Agent, LoadOptions, NoPlugins, load_agent_text};
use std::path::Path;

/// A mountain-car learner reading a 7 × 7 = 49-feature basis; `fa` declares and connects its
/// FA(s) to `learner.fa`.
fn agent(fa: &str) -> String {
    format!(
        "module LearningManager manager\n\
         module MountainCarTask car\n\
         module NGnet basis\n\
         module QLambda learner\n\
         basis.config = {{ levels = (7, 7)  min = (-1.2, -0.07)  max = (0.5, 0.07) }}\n\
         connect manager.episode_start, car.episode_start\n\
         connect manager.episode_start, learner.episode_start\n\
         connect car.end_of_episode, manager.end_of_episode\n\
         connect basis.features, learner.features\n\
         connect car.state, learner.state\n\
         connect car.reward, learner.reward\n\
         connect car.end_of_episode, learner.end_of_episode\n\
         connect learner.action, car.action\n\
         {fa}"
    )
}

fn load(text: &str) -> Result<Agent, String> {
    let mut registry = Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    load_agent_text(
        Path::new("t.agent"),
        text,
        &mut registry,
        &mut NoPlugins,
        &LoadOptions::default(),
    )
    .map_err(|f| f.render())
}

fn instance<'a>(agent: &'a Agent, name: &str) -> &'a dyn Module {
    let i = agent
        .program
        .modules
        .iter()
        .position(|m| m.name == name)
        .unwrap_or_else(|| panic!("no module `{name}`"));
    agent.instances[i].as_ref()
}

/// The features the built module `name` declares on its `fa` port.
fn features(agent: &Agent, name: &str) -> Dim {
    let shapes = instance(agent, name).shapes();
    let (_, dim) = shapes[0]
        .dims
        .iter()
        .find(|(n, _)| *n == "features")
        .expect("an FA declares its features");
    *dim
}

/// The refusal of `text`.
fn refusal(text: &str) -> String {
    load(text).err().expect("the agent is refused")
}

/// The number of parameters the built FA `name` saves.
fn theta_len(agent: &Agent, name: &str) -> usize {
    let params = instance(agent, name).save_params().expect("an FA saves θ");
    params["theta"].as_array().expect("θ is a list").len()
}

#[test]
fn a_linear_fa_without_features_gets_the_basis_size() {
    let agent = load(&agent(
        "module LinearFA q\nq.config = { actions = 3 }\nconnect q.fa, learner.fa\n",
    ))
    .unwrap();
    assert_eq!(features(&agent, "q"), Dim::Is(49));
    assert_eq!(theta_len(&agent, "q"), 49 * 3);
}

#[test]
fn a_wire_fitting_fa_without_features_gets_the_basis_size() {
    let agent = load(&agent(
        "module WireFitting q\nq.config = { min = (-1)  max = (1)  levels = (3) }\n\
         connect q.fa, learner.fa\n",
    ))
    .unwrap();
    assert_eq!(features(&agent, "q"), Dim::Is(49));
    // 3 wires, each θ_i (49) and U_i (1).
    assert_eq!(theta_len(&agent, "q"), 3 * (49 + 1));
}

#[test]
fn the_size_reaches_sub_fas_through_a_structured_fa() {
    let agent = load(&agent(
        "module LinearFA lift\nmodule LinearFA down\nmodule StructuredFA q\n\
         lift.config = { actions = 2 }\ndown.config = { features = 49  actions = 1 }\n\
         connect lift.fa, q.sub\nconnect down.fa, q.sub\nconnect q.fa, learner.fa\n",
    ))
    .unwrap();
    assert_eq!(features(&agent, "lift"), Dim::Is(49));
    assert_eq!(theta_len(&agent, "lift"), 49 * 2);
}

#[test]
fn an_fa_nothing_sizes_is_refused_at_its_declaration() {
    let e = refusal(&agent(
        "module LinearFA spare\nspare.config = { actions = 2 }\n\
         module LinearFA q\nq.config = { features = 49  actions = 3 }\nconnect q.fa, learner.fa\n",
    ));
    assert!(
        e.starts_with(
            "error: module `spare` (LinearFA) does not know its features: its config does not give them and `spare.fa` is not connected\n"
        ),
        "{e}"
    );
    assert!(e.contains("--> t.agent:14:17\n"), "{e}");
    assert!(
        e.contains("hint: give `features = N` in `spare.config`, or connect `spare.fa` to"),
        "{e}"
    );
}

#[test]
fn sub_fas_of_an_unconnected_structured_fa_are_refused() {
    let e = refusal(&agent(
        "module LinearFA q\nq.config = { features = 49  actions = 3 }\nconnect q.fa, learner.fa\n\
         module LinearFA lift\nlift.config = { actions = 2 }\nmodule StructuredFA spare\n\
         connect lift.fa, spare.sub\n",
    ));
    assert!(
        e.starts_with(
            "error: module `lift` (LinearFA) does not know its features: its config does not give them and no module connected to `lift.fa` knows them\n"
        ),
        "{e}"
    );
}

#[test]
fn a_given_size_that_disagrees_with_the_basis_is_still_refused() {
    let e = refusal(&agent(
        "module LinearFA q\nq.config = { features = 81  actions = 3 }\nconnect q.fa, learner.fa\n",
    ));
    assert!(
        e.starts_with(
            "error: sizes disagree at `learner`: `fa` gets features = 81 from `q.fa`, but `features` got len = 49 from `basis.features`\n"
        ),
        "{e}"
    );
}

#[test]
fn sub_fas_sized_from_the_learner_still_disagree_with_a_given_sibling() {
    let e = refusal(&agent(
        "module LinearFA lift\nmodule LinearFA down\nmodule StructuredFA q\n\
         lift.config = { actions = 2 }\ndown.config = { features = 30  actions = 1 }\n\
         connect lift.fa, q.sub\nconnect down.fa, q.sub\nconnect q.fa, learner.fa\n",
    ));
    assert!(e.contains("sizes disagree at `"), "{e}");
    assert!(e.contains("30") && e.contains("49"), "{e}");
}

#[test]
fn loaded_parameters_are_checked_against_the_bound_size() {
    let mut agent = load(&agent(
        "module LinearFA q\nq.config = { actions = 3 }\nconnect q.fa, learner.fa\n",
    ))
    .unwrap();
    let i = agent
        .program
        .modules
        .iter()
        .position(|m| m.name == "q")
        .unwrap();
    let q = &mut agent.instances[i];
    let wrong = serde_json::json!({ "theta": vec![0.0; 81 * 3] });
    let e = q.load_params(&wrong).unwrap_err();
    assert_eq!(e.message, "243 parameters given, the FA has 147");
    let right = serde_json::json!({ "theta": vec![0.5; 49 * 3] });
    q.load_params(&right).unwrap();
}

#[test]
fn features_are_left_out_not_given_as_zero() {
    let e = refusal(&agent(
        "module LinearFA q\nq.config = { features = 0  actions = 3 }\nconnect q.fa, learner.fa\n",
    ));
    assert!(
        e.contains("must be at least 1 (or left out: as many as the connected basis makes)"),
        "{e}"
    );
}
