//! Where a step can be taken (docs/humanoid.md): for placements of the swing foot on a 5 cm
//! grid, put it down and shift onto either foot; print which placements fall.
//!
//!   cargo run --release -p skyrs-humanoid --example step-workspace

use skyrs_humanoid::Model;
use skyrs_humanoid::workspace::{StepTrial, step_falls};

fn main() {
    let model = Model::bundled();
    let outwards = [0.0, 0.05, 0.10];
    println!(
        "Swing foot moved dx forward and `outward` away from the stance foot (feet start 0.16 m apart), in sf moves of at most 5 cm, then down, then a shift onto the moved foot / back onto the stance foot, then 2 s standing.\n"
    );
    print!("| dx (m) |");
    for o in outwards {
        print!(" outward {o:.2} m |");
    }
    println!();
    println!("|---|{}", "---|".repeat(outwards.len()));
    for i in -5..=6 {
        let dx = f64::from(i) * 0.05;
        print!("| {dx:+.2} |");
        for outward in outwards {
            let cell: Vec<&str> = [true, false]
                .into_iter()
                .map(|onto_moved| {
                    let t = StepTrial {
                        dx,
                        outward,
                        onto_moved,
                    };
                    if step_falls(&model, t, 0.05, 2.0) {
                        "falls"
                    } else {
                        "ok"
                    }
                })
                .collect();
            print!(" {} |", cell.join(" / "));
        }
        println!();
    }
}
