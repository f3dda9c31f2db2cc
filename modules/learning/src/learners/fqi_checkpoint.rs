//! How fitted Q iteration's stored episodes are written into a checkpoint and read back:
//! one object per episode with its samples as columns, a state's features as the hex digits of
//! their f64 bits (exact, and far faster to write than JSON numbers).

use super::fqi::{Episode, Sample, StoredState};
use skyrs_api::Action;

/// A stored state's features as one string of their f64 bits, 16 hex digits each. A
/// checkpoint holds thousands of states of hundreds of features; as JSON numbers, one value
/// each, writing the checkpoint of the ten best 75 s walking episodes took ≈ 0.6 s at every
/// episode boundary, as one string per state a small fraction of that (docs/performance.md).
pub(super) fn bits_to_hex(xs: &[f64]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut out = String::with_capacity(16 * xs.len());
    for x in xs {
        let bits = x.to_bits();
        for shift in (0..16).rev() {
            out.push(DIGITS[((bits >> (4 * shift)) & 0xf) as usize] as char);
        }
    }
    out
}

/// The inverse of [`bits_to_hex`]; `None` for a string that is not one.
pub(super) fn hex_to_bits(hex: &str) -> Option<Vec<f64>> {
    // Hex digits only: `from_str_radix` alone would also take a sign.
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) || !hex.len().is_multiple_of(16) {
        return None;
    }
    (0..hex.len() / 16)
        .map(|i| {
            u64::from_str_radix(&hex[16 * i..16 * i + 16], 16)
                .ok()
                .map(f64::from_bits)
        })
        .collect()
}

/// An episode by columns: every state's features in one hex string (`x_bits`, cut by
/// `x_lens`), and each field of the samples as one list. An object per state and per sample
/// (the layout `episode_from_json` also reads) costs a map and its keys each, which made
/// copying the stored episodes for a checkpoint most of the checkpoint's time.
pub(super) fn episode_to_json(e: &Episode) -> serde_json::Value {
    use serde_json::Value as J;
    let all: Vec<f64> = e.states.iter().flat_map(|s| s.x.iter().copied()).collect();
    let column = |f: &dyn Fn(&Sample) -> J| J::Array(e.samples.iter().map(f).collect());
    serde_json::json!({
        "ret": e.ret,
        "x_bits": bits_to_hex(&all),
        "x_lens": e.states.iter().map(|s| s.x.len()).collect::<Vec<_>>(),
        "sel": e.states.iter().map(|s| s.sel.as_ref().map_or(J::Null, |sel| sel.as_slice().into())).collect::<Vec<_>>(),
        "sample_x": column(&|s| s.x.into()),
        "sample_space": column(&|s| s.u.space.into()),
        "sample_index": column(&|s| s.u.index.into()),
        "sample_params": column(&|s| s.u.params.as_slice().into()),
        "sample_reward": column(&|s| s.reward.into()),
        "sample_next": column(&|s| s.next.map_or(J::Null, Into::into)),
    })
}

/// Reads [`episode_to_json`]'s columns.
fn episode_from_columns(v: &serde_json::Value) -> Result<Episode, serde_json::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    let hex = v["x_bits"]
        .as_str()
        .ok_or_else(|| serde_json::Error::custom("`x_bits` is not a string"))?;
    let all = hex_to_bits(hex)
        .ok_or_else(|| serde_json::Error::custom("`x_bits` is not hex f64 bits"))?;
    let lens = Vec::<usize>::deserialize(&v["x_lens"])?;
    let sel = Vec::<Option<Vec<i64>>>::deserialize(&v["sel"])?;
    if lens.iter().try_fold(0usize, |a, &n| a.checked_add(n)) != Some(all.len())
        || sel.len() != lens.len()
    {
        return Err(serde_json::Error::custom(
            "`x_lens` and `sel` do not match the stored features",
        ));
    }
    let mut at = 0;
    let states = lens
        .iter()
        .zip(sel)
        .map(|(&n, sel)| {
            at += n;
            StoredState {
                x: all[at - n..at].to_vec(),
                sel,
            }
        })
        .collect();
    let x = Vec::<usize>::deserialize(&v["sample_x"])?;
    let space = Vec::<usize>::deserialize(&v["sample_space"])?;
    let index = Vec::<usize>::deserialize(&v["sample_index"])?;
    let params = Vec::<Vec<f64>>::deserialize(&v["sample_params"])?;
    let reward = Vec::<f64>::deserialize(&v["sample_reward"])?;
    let next = Vec::<Option<usize>>::deserialize(&v["sample_next"])?;
    let n = x.len();
    if [
        space.len(),
        index.len(),
        params.len(),
        reward.len(),
        next.len(),
    ] != [n; 5]
    {
        return Err(serde_json::Error::custom(
            "the sample columns differ in length",
        ));
    }
    let samples = (0..n)
        .zip(params)
        .map(|(i, params)| Sample {
            x: x[i],
            u: Action {
                space: space[i],
                index: index[i],
                params,
            },
            reward: reward[i],
            next: next[i],
        })
        .collect();
    Ok(Episode {
        ret: f64::deserialize(&v["ret"])?,
        states,
        samples,
    })
}

pub(super) fn episode_from_json(v: &serde_json::Value) -> Result<Episode, serde_json::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    if v.get("x_lens").is_some() {
        return episode_from_columns(v);
    }
    /// The layout of earlier checkpoints, an object per state and per sample: `x_bits`, or
    /// `x`, a list of numbers, in the oldest.
    #[derive(serde::Deserialize)]
    struct S {
        #[serde(default)]
        x: Option<Vec<f64>>,
        #[serde(default)]
        x_bits: Option<String>,
        sel: Option<Vec<i64>>,
    }
    #[derive(serde::Deserialize)]
    struct T {
        x: usize,
        space: usize,
        index: usize,
        params: Vec<f64>,
        reward: f64,
        next: Option<usize>,
    }
    // Read from borrowed values: a clone of the stored episodes would double the work.
    let states = Vec::<S>::deserialize(&v["states"])?;
    let samples = Vec::<T>::deserialize(&v["samples"])?;
    let states = states
        .into_iter()
        .map(|s| {
            let x = match (s.x_bits, s.x) {
                (Some(hex), _) => hex_to_bits(&hex)
                    .ok_or_else(|| serde_json::Error::custom("`x_bits` is not hex f64 bits"))?,
                (None, Some(x)) => x,
                (None, None) => return Err(serde_json::Error::missing_field("x_bits")),
            };
            Ok(StoredState { x, sel: s.sel })
        })
        .collect::<Result<Vec<_>, serde_json::Error>>()?;
    Ok(Episode {
        ret: f64::deserialize(&v["ret"])?,
        states,
        samples: samples
            .into_iter()
            .map(|t| Sample {
                x: t.x,
                u: Action {
                    space: t.space,
                    index: t.index,
                    params: t.params,
                },
                reward: t.reward,
                next: t.next,
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_episodes_round_trip_through_json() {
        let ep = Episode {
            ret: 1.5,
            states: vec![
                StoredState {
                    x: vec![0.25, 0.75],
                    sel: Some(vec![1, 2]),
                },
                StoredState {
                    x: vec![1.0, 0.0],
                    sel: None,
                },
            ],
            samples: vec![Sample {
                x: 0,
                u: Action {
                    space: 2,
                    index: 4,
                    params: vec![0.1, -0.1],
                },
                reward: 1.5,
                next: Some(1),
            }],
        };
        let columns = episode_to_json(&ep);
        assert_eq!(columns["x_lens"], serde_json::json!([2, 2]));
        assert_eq!(columns["sample_next"], serde_json::json!([1]));
        assert_eq!(episode_from_json(&columns).unwrap(), ep);
        // Columns that do not fit each other are refused, not cut.
        let mut bad = columns.clone();
        bad["x_lens"] = serde_json::json!([2, 3]);
        assert!(episode_from_json(&bad).is_err());
        let mut bad = columns.clone();
        bad["sample_reward"] = serde_json::json!([]);
        assert!(episode_from_json(&bad).is_err());
        // The layouts of earlier checkpoints, an object per state and per sample, with the
        // features as bits or (the oldest) as numbers, still load.
        let sample = serde_json::json!({ "x": 0, "space": 2, "index": 4, "params": [0.1, -0.1], "reward": 1.5, "next": 1 });
        let objects = |x_of: &dyn Fn(&StoredState) -> (&'static str, serde_json::Value)| {
            let states: Vec<serde_json::Value> = ep
                .states
                .iter()
                .map(|s| {
                    let (k, v) = x_of(s);
                    serde_json::json!({ k: v, "sel": s.sel })
                })
                .collect();
            serde_json::json!({ "ret": 1.5, "states": states, "samples": [sample.clone()] })
        };
        let bits = objects(&|s| ("x_bits", bits_to_hex(&s.x).into()));
        assert_eq!(episode_from_json(&bits).unwrap(), ep);
        let numbers = objects(&|s| ("x", serde_json::json!(s.x)));
        assert_eq!(episode_from_json(&numbers).unwrap(), ep);
    }

    #[test]
    fn features_round_trip_bit_for_bit_as_hex() {
        let xs = [0.1 + 0.2, -0.0, 5e-324, f64::MAX, -1.0 / 3.0, f64::INFINITY];
        let hex = bits_to_hex(&xs);
        assert_eq!(&hex[..16], "3fd3333333333334", "0.1 + 0.2");
        assert_eq!(&hex[16..32], "8000000000000000", "-0");
        let back = hex_to_bits(&hex).unwrap();
        assert!(
            back.iter()
                .zip(&xs)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let nan = hex_to_bits(&bits_to_hex(&[f64::NAN])).unwrap();
        assert_eq!(nan[0].to_bits(), f64::NAN.to_bits());
        assert!(hex_to_bits("3fd333333333333").is_none(), "15 digits");
        assert!(hex_to_bits("3fd333333333333g").is_none(), "not hex");
        assert!(hex_to_bits("é3fd33333333333").is_none(), "not ASCII");
        assert!(hex_to_bits("+fd3333333333334").is_none(), "a sign");
        assert_eq!(hex_to_bits(""), Some(vec![]));
    }
}
