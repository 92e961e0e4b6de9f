//! `tdadp soil curve SOIL`: the wheel–soil curve of a built-in soil (the field plant's
//! terramechanics) as `soil_curve.csv` and a figure.

use crate::Failure;
use std::path::PathBuf;
use tdadp::plant::terramechanics::CurveSettings;

/// `tdadp soil curve`: bad settings or an occupied folder are exit 2 with nothing written.
pub fn curve(
    settings: &CurveSettings,
    out: Option<PathBuf>,
    svg: bool,
    force: bool,
) -> Result<u8, Failure> {
    let points = settings.curve().map_err(Failure::input)?;
    let target = out.unwrap_or_else(|| {
        tdadp_output::folder::free_folder("runs".as_ref(), &format!("soil-{}", settings.soil))
    });
    tdadp_output::folder::check_target(&target, force).map_err(Failure::input)?;
    let dir = tdadp_output::soil::write_curve(&target, settings, &points, svg, force)
        .map_err(Failure::other)?;
    say!("wrote {}", dir.display());
    Ok(0)
}
