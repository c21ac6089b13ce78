//! Flag values shared by the subcommands: how each is parsed and judged, so
//! that a value is refused with the rule it breaks (a negative number parses,
//! then is judged), and the camera flags `render` and `view` both take.

use anyhow::{bail, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use glam::Vec3;
use std::path::Path;
use svocast::octree::NodeStore;
use svocast::render::{model_bounds, Camera, DEFAULT_FOV, WARM_UP_S};
use svocast::traverse::{Algo, Leaf};
use svocast::voxelize::MAX_LEVELS;

/// `X,Y,Z`, as viewer scripts' `camera` command takes it too.
pub(crate) use svocast::geom::parse_vec3;

/// Largest `--page-size`, in nodes: the largest page the page store reads
/// (2^30 once asked the writer for a 16 GiB buffer).
pub(crate) use svocast::store::layout::MAX_PAGE_SIZE;

/// Largest picture side, in pixels.
pub(crate) const MAX_SIDE: u32 = 16384;

/// Where the camera is: `render`'s and `view`'s flags.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct CameraArgs {
    /// Camera position [default: the whole model in view, seen from its front,
    /// right and above].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub(crate) eye: Option<Vec3>,
    /// Point looked at [default: the centre of the model's bounding box].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub(crate) target: Option<Vec3>,
    /// The direction that is up in the picture.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, default_value = "0,1,0", allow_hyphen_values = true)]
    pub(crate) up: Vec3,
    /// Vertical field of view in degrees, more than 0 and less than 180.
    #[arg(long, value_name = "DEG", value_parser = parse_fov, default_value_t = DEFAULT_FOV, allow_negative_numbers = true)]
    pub(crate) fov: f32,
}

impl CameraArgs {
    /// What can be judged before anything loads: a zero `--up`, and with both
    /// `--eye` and `--target` given, a view with no direction or an `--up`
    /// along it.
    pub(crate) fn check(&self) -> Result<()> {
        if self.up.length() == 0.0 {
            bail!("--up must not be 0,0,0: it is the direction that is up in the picture");
        }
        if let (Some(eye), Some(target)) = (self.eye, self.target) {
            degenerate(eye, target, self.up, "--target")?;
        }
        Ok(())
    }

    /// The camera these flags describe for the model in `store`, `width` ×
    /// `height` pixels: by default [`Camera::fit`], the whole model in view;
    /// `--target` alone moves that view to look at it from the same offset,
    /// `--eye` alone looks from there at the model's centre.
    pub(crate) fn camera<S: NodeStore + ?Sized>(&self, store: &S, width: u32, height: u32) -> Result<Camera> {
        let fit = Camera::fit(&model_bounds(store), self.up, self.fov, width, height);
        let target = self.target.unwrap_or(fit.target);
        let eye = self.eye.unwrap_or(target + (fit.eye - fit.target));
        if !eye.is_finite() {
            let b = model_bounds(store);
            bail!(
                "the model spans {} to {}: too large for f32 to place a camera far enough away to see it \
                 whole; give --eye (and --target)",
                show(b.min),
                show(b.max)
            );
        }
        let what =
            if self.target.is_some() { "--target" } else { "the model's centre (the default --target)" };
        degenerate(eye, target, self.up, what)?;
        Ok(Camera::new(eye, target, self.up, self.fov, width, height))
    }
}

/// Refuses a camera without a view direction or with `up` along it.
fn degenerate(eye: Vec3, target: Vec3, up: Vec3, target_is: &str) -> Result<()> {
    // Relative to the points' magnitude only, so that a model at 1e-15 (or
    // 1e30) is not taken for one point.
    let f = target - eye;
    if f.abs().max_element() <= f32::EPSILON * eye.abs().max_element().max(target.abs().max_element()) {
        bail!(
            "--eye {} is the same point as {target_is}, so the camera has no direction to look in",
            show(eye)
        );
    }
    if svocast::geom::unit(f).cross(svocast::geom::unit(up)).length() < 1e-6 {
        bail!(
            "--up {} is parallel to the view direction (--eye {} to {}), so nothing says which way is up; give another --up",
            show(up),
            show(eye),
            show(target)
        );
    }
    Ok(())
}

/// A point or direction as `--eye` and its kin take it.
pub(crate) fn show(v: Vec3) -> String {
    format!("{},{},{}", v.x, v.y, v.z)
}

/// The field of view, judged: the ends are excluded (0° sees nothing, 180° is
/// a plane).
pub(crate) fn parse_fov(s: &str) -> Result<f32, String> {
    let rule = "must be greater than 0 and less than 180 degrees (0 and 180 themselves are not allowed)";
    real(s, "degrees", |v| v > 0.0 && v < 180.0, rule)
}

/// A whole number, negative ones included, so the caller can judge it.
fn whole(s: &str) -> Result<i64, String> {
    s.trim().parse::<i64>().map_err(|_| format!("expected a whole number, got '{s}'"))
}

/// A whole number in `lo..=hi`, refused with `rule` otherwise.
fn in_range(s: &str, lo: i64, hi: i64, rule: &str) -> Result<u32, String> {
    let v = whole(s)?;
    if (lo..=hi).contains(&v) {
        Ok(v as u32)
    } else {
        Err(rule.into())
    }
}

/// `--levels`: the octree's depth.
pub(crate) fn parse_levels(s: &str) -> Result<u32, String> {
    in_range(s, 1, MAX_LEVELS as i64, &format!("must be between 1 and {MAX_LEVELS} (the octree's depth)"))
}

/// `--width`, `--height`.
pub(crate) fn parse_side(s: &str) -> Result<u32, String> {
    in_range(s, 1, MAX_SIDE as i64, &format!("must be between 1 and {MAX_SIDE} pixels"))
}

/// A count that must be at least 1 (`--frames`, `--strands`).
pub(crate) fn parse_positive(s: &str) -> Result<usize, String> {
    in_range(s, 1, u32::MAX as i64, "must be at least 1").map(|v| v as usize)
}

/// A count or depth that may be 0 (`--stop-depth`, `--threads`).
pub(crate) fn parse_count(s: &str) -> Result<u32, String> {
    in_range(s, 0, u32::MAX as i64, "must be 0 or more")
}

/// `--threads`: 0 means one per core.
pub(crate) fn parse_threads(s: &str) -> Result<usize, String> {
    in_range(s, 0, 4096, "must be between 0 (one per core) and 4096").map(|v| v as usize)
}

/// `--page-size`: a power of two.
pub(crate) fn parse_page_size(s: &str) -> Result<u32, String> {
    let v = in_range(s, 1, MAX_PAGE_SIZE as i64, "must be a power of two from 1 to 2^20 (1048576)")?;
    if v.is_power_of_two() {
        Ok(v)
    } else {
        Err(format!("must be a power of two (the page table splits node indices with shifts), not {v}"))
    }
}

/// A finite number of `unit`, refused with `rule` unless `ok`.
fn real<T: std::str::FromStr + Into<f64> + Copy>(
    s: &str,
    unit: &str,
    ok: impl Fn(f64) -> bool,
    rule: &str,
) -> Result<T, String> {
    let v = s.trim().parse::<T>().map_err(|_| format!("expected a number of {unit}, got '{s}'"))?;
    let x: f64 = v.into();
    if x.is_finite() && ok(x) {
        Ok(v)
    } else {
        Err(rule.into())
    }
}

/// `--lod`: the factor on a pixel's footprint, a positive finite number.
pub(crate) fn parse_lod(s: &str) -> Result<f32, String> {
    let rule =
        "must be a positive finite factor on the pixel's footprint (1: a node no larger than its pixel)";
    let v = s.trim().parse::<f32>().map_err(|_| format!("expected a number (the factor), got '{s}'"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(rule.into())
    }
}

/// `--memory-budget`: megabytes, more than 0.
pub(crate) fn parse_megabytes(s: &str) -> Result<f64, String> {
    real(s, "MB", |v| v > 0.0, "must be a positive number of MB")
}

/// Seconds, 0 or more (`--fixed-step`, `--until-loaded-timeout`).
pub(crate) fn parse_seconds(s: &str) -> Result<f32, String> {
    real(s, "seconds", |v| v >= 0.0, "must be 0 or more seconds")
}

/// The warm-up `render` and `accuracy` trace before timing `frames` frames:
/// `--warmup` if given, else [`WARM_UP_S`] when more than one frame is timed
/// and none for a single frame.
pub(crate) fn warm_up_seconds(warmup: Option<f32>, frames: usize) -> f64 {
    warmup.map_or(if frames > 1 { WARM_UP_S } else { 0.0 }, f64::from)
}

/// `--algo`: the traversal names, each with what it is, for the help.
pub(crate) fn algo_parser() -> impl TypedValueParser<Value = Algo> {
    let values = Algo::ALL.iter().map(|&a| {
        PossibleValue::new(a.name()).help(match a {
            Algo::Scalar => "the thesis's single-ray traversal (appendix A.1.1-A.1.2)",
            Algo::Packet => "its 8-ray packet traversal (A.1.3-A.1.5)",
            Algo::PacketFast => {
                "the packet traversal with one child order per packet: the fastest, the default"
            }
            Algo::Esvo => "Laine and Karras's efficient sparse voxel octree traversal",
        })
    });
    PossibleValuesParser::new(values.collect::<Vec<_>>())
        .map(|s| Algo::from_name(&s).unwrap_or_else(Algo::fastest))
}

/// `--leaf`: the leaf shapes, each with what it is, for the help.
pub(crate) fn leaf_parser() -> impl TypedValueParser<Value = Leaf> {
    let values = Leaf::ALL.iter().map(|&l| {
        PossibleValue::new(l.name()).help(match l {
            Leaf::Cube => "the leaf's cube, hit where the ray enters it",
            Leaf::Sphere => "a ball of radius sqrt(2) half edges around the leaf's centre, within its cube",
            Leaf::Plane => {
                "the surface's own plane in the leaf: a slab along its normal holding its triangles                  (cube where the file has none)"
            }
        })
    });
    PossibleValuesParser::new(values.collect::<Vec<_>>()).map(|s| Leaf::from_name(&s).unwrap_or_default())
}

/// Refuses a directory given where a file is read, before anything else is.
pub(crate) fn check_input(path: &Path, expected: &str) -> Result<()> {
    if path.is_dir() {
        bail!("{} is a directory; expected {expected}", path.display());
    }
    Ok(())
}

/// Refuses an output that is the input itself (by device and inode, so a
/// symlink, a hard link or a `dir/../` detour is seen through): writing it
/// would replace what is being read.
pub(crate) fn check_output_not_input(input: &Path, output: &Path, flag: &str) -> Result<()> {
    if svocast::util::files::same_file(input, output) {
        bail!(
            "{flag} {} is the input {} itself; writing it would replace the input (name another file)",
            output.display(),
            input.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_parsed_then_judged() {
        assert_eq!(parse_vec3(" 1, -2.5,3e1").unwrap(), Vec3::new(1.0, -2.5, 30.0));
        for bad in ["1,2", "a,b,c", "1,2,inf", "1,2,3,4", ""] {
            assert!(parse_vec3(bad).unwrap_err().contains("X,Y,Z"), "{bad}");
        }
        assert_eq!(parse_fov("179.5").unwrap(), 179.5);
        for bad in ["-10", "0", "180", "nan", "inf"] {
            assert!(parse_fov(bad).unwrap_err().contains("greater than 0 and less than 180"), "{bad}");
        }
        assert!(parse_fov("wide").unwrap_err().contains("'wide'"));
        assert_eq!(parse_levels("21").unwrap(), 21);
        for bad in ["0", "22", "-1", "30"] {
            assert!(parse_levels(bad).unwrap_err().contains("between 1 and 21"), "{bad}");
        }
        assert!(parse_levels("1.5").unwrap_err().contains("whole number"));
        assert!(parse_side("-5").unwrap_err().contains("between 1 and 16384"));
        assert!(parse_positive("0").unwrap_err().contains("at least 1"));
        assert!(parse_count("-1").unwrap_err().contains("0 or more"));
        assert_eq!(parse_threads("0").unwrap(), 0);
        assert_eq!(parse_page_size("4096").unwrap(), 4096);
        assert!(parse_page_size("1000").unwrap_err().contains("power of two"));
        assert_eq!(parse_page_size("1048576").unwrap(), MAX_PAGE_SIZE);
        for huge in ["1073741824", "2147483648", "2097152"] {
            assert!(parse_page_size(huge).unwrap_err().contains("2^20 (1048576)"), "{huge}");
        }
        assert!(parse_page_size("-4").unwrap_err().contains("power of two"));
        assert!(parse_megabytes("-5").unwrap_err().contains("positive"));
        assert!(parse_megabytes("0").unwrap_err().contains("positive"));
        assert!(parse_seconds("-1").unwrap_err().contains("0 or more"));
    }

    #[test]
    fn degenerate_cameras_say_what_is_wrong() {
        let args =
            |eye: Option<Vec3>, target: Option<Vec3>, up: Vec3| CameraArgs { eye, target, up, fov: 40.0 };
        let e = args(Some(Vec3::ZERO), Some(Vec3::ZERO), Vec3::Y).check().unwrap_err().to_string();
        assert!(e.contains("no direction"), "{e}");
        let e =
            args(Some(Vec3::new(0.0, 0.0, 5.0)), Some(Vec3::ZERO), Vec3::Z).check().unwrap_err().to_string();
        assert!(e.contains("--up 0,0,1 is parallel"), "{e}");
        let e = args(None, None, Vec3::ZERO).check().unwrap_err().to_string();
        assert!(e.contains("--up must not be 0,0,0"), "{e}");
        // Only the eye: judged once the model's centre is known.
        assert!(args(Some(Vec3::ZERO), None, Vec3::Y).check().is_ok());
        let tree = svocast::octree::Octree::from_mesh(
            &svocast::mesh::Mesh::bundled(),
            &svocast::voxelize::Options { levels: 3, method: Default::default(), progress: None },
        )
        .unwrap();
        let centre = model_bounds(&tree).center();
        let e = args(Some(centre), None, Vec3::Y).camera(&tree, 8, 8).unwrap_err().to_string();
        assert!(e.contains("the model's centre"), "{e}");
        // Only the target: the default view's offset, around it.
        let t = Vec3::new(1.0, 2.0, 3.0);
        let fit = args(None, None, Vec3::Y).camera(&tree, 8, 8).unwrap();
        let moved = args(None, Some(t), Vec3::Y).camera(&tree, 8, 8).unwrap();
        assert!(((moved.eye - moved.target) - (fit.eye - fit.target)).length() < 1e-5);
        assert_eq!(moved.target, t);
    }
}
