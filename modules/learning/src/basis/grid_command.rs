//! `skyrs ngnet grid` / `skyrs-ngnet-grid`: an NGnet grid file from the command line.

use super::ngnet::{Grid, grid_file_text};

/// `skyrs ngnet grid` / `skyrs-ngnet-grid`: parses `--levels 3,9,5 --min a,b,c --max a,b,c
/// [--widths ...] [--width-scale 0.5] [--out FILE]` and returns the grid file text (written to
/// `--out` if given).
pub fn ngnet_grid_command(args: &[String]) -> Result<String, String> {
    let mut levels = None;
    let (mut min, mut max, mut widths) = (None, None, None);
    let mut scale = 0.5;
    let mut out = None;
    let mut it = args.iter();
    let list = |s: Option<&String>, name: &str| -> Result<Vec<f64>, String> {
        let s = s.ok_or(format!("{name} needs a value"))?;
        s.split(',')
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("{name}: `{t}` is not a number"))
            })
            .collect()
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--levels" => {
                levels = Some(
                    list(it.next(), "--levels")?
                        .into_iter()
                        .map(|v| v as usize)
                        .collect::<Vec<_>>(),
                )
            }
            "--min" => min = Some(list(it.next(), "--min")?),
            "--max" => max = Some(list(it.next(), "--max")?),
            "--widths" => widths = Some(list(it.next(), "--widths")?),
            "--width-scale" => {
                scale = list(it.next(), "--width-scale")?
                    .first()
                    .copied()
                    .unwrap_or(0.5)
            }
            "--out" | "-o" => out = Some(it.next().ok_or("--out needs a file")?.clone()),
            other => {
                return Err(format!(
                    "unknown argument `{other}` (valid: --levels, --min, --max, --widths, --width-scale, --out)"
                ));
            }
        }
    }
    let levels = levels.ok_or("--levels is required, e.g. --levels 3,9,5,3")?;
    let min = min.ok_or("--min is required")?;
    let max = max.ok_or("--max is required")?;
    let mut grid = Grid::with_auto_widths(levels, min, max, scale);
    if let Some(w) = widths {
        grid.sigma = w;
    }
    let text = grid_file_text(&grid)?;
    if let Some(path) = out {
        std::fs::write(&path, &text).map_err(|e| format!("cannot write {path}: {e}"))?;
    }
    Ok(text)
}
