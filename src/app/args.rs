//! Options shared by several subcommands, and the parsers for compound
//! command-line values (`X,Y,HEADING_DEG`, `WxH`).

/// The camera overrides of `render`, `servo` and `dataset` (each `None`
/// keeps the scene's value).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CameraArgs {
    /// Image size WxH (px); the sensor keeps its physical size (pitch
    /// scales), and the scene's pixel-valued settings (servo target radius
    /// and gain, state thresholds, smallest blob) scale with the width.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Supersamples per pixel along each axis (N → N×N).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Gaussian sensor noise σ (8-bit levels).
    #[arg(long)]
    pub noise: Option<f64>,
}

impl CameraArgs {
    /// The library's form of these overrides.
    pub fn overrides(&self) -> crate::scene::CameraOverrides {
        crate::scene::CameraOverrides { size: self.size, spp: self.spp, noise: self.noise, ..Default::default() }
    }
}

/// A command-line parser for a library enum that does not know clap: `all`
/// its values, `name` their spellings, which `--help` lists as the possible
/// values and which are the only ones accepted.
pub fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(all.iter().map(|&v| name(v)))
        // clap has checked the name, so the search finds it.
        .map(move |s: String| all.iter().copied().find(|&v| name(v) == s).unwrap_or(all[0]))
}

/// An image size `WxH` (px), as `--size` takes and `--help` shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size(pub u32, pub u32);

impl From<(u32, u32)> for Size {
    fn from((w, h): (u32, u32)) -> Self {
        Size(w, h)
    }
}

impl From<Size> for (u32, u32) {
    fn from(s: Size) -> Self {
        (s.0, s.1)
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.0, self.1)
    }
}

impl std::str::FromStr for Size {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        parse_size(s).map(Size::from)
    }
}

/// `X,Y,HEADING_DEG` (mm, mm, degrees) → (x, y, heading in rad).
pub fn parse_robot(s: &str) -> Result<(f64, f64, f64), String> {
    let v = parse_list(s, 3, "X,Y,HEADING_DEG (mm, mm, deg)")?;
    Ok((v[0], v[1], v[2].to_radians()))
}

/// `X,Y` (mm).
pub fn parse_ball(s: &str) -> Result<[f64; 2], String> {
    let v = parse_list(s, 2, "X,Y (mm)")?;
    Ok([v[0], v[1]])
}

/// `WxH` (px).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("size `{s}`: expected WxH, e.g. 640x480"))?;
    let p = |t: &str| t.trim().parse::<u32>().ok().filter(|v| (1..=16384).contains(v));
    match (p(w), p(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("size `{s}`: width and height must be integers in 1..=16384")),
    }
}

fn parse_list(s: &str, n: usize, what: &str) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|_| format!("`{s}`: `{}` is not a number; expected {what}", t.trim())))
        .collect::<Result<_, _>>()?;
    if v.len() != n {
        return Err(format!("`{s}`: expected {n} comma-separated numbers {what}, got {}", v.len()));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(format!("`{s}`: {bad} is not a finite number"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(parse_ball("1.5, -2").unwrap(), [1.5, -2.0]);
        let (x, y, h) = parse_robot("0,500,90").unwrap();
        assert_eq!((x, y), (0.0, 500.0));
        assert!((h - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(parse_size("160x120").unwrap(), (160, 120));
        assert!(parse_ball("1,2,3").unwrap_err().contains("expected 2"));
        assert!(parse_robot("a,b,c").unwrap_err().contains("`a` is not a number"));
        assert!(parse_size("0x10").is_err());
        assert!(parse_ball("nan,1").is_err());
    }
}
