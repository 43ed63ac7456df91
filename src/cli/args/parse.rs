//! Parsers of the values flags take: ranges, sizes, units, noise.

/// `--noise`: 2D noise in pixels per axis, or a fitted detector error model.
#[derive(Debug, Clone)]
pub enum Noise {
    Pixels(f64),
    Fitted(std::sync::Arc<sweeppose_core::synth::detector::DetectorModel>),
}

impl Noise {
    /// The pixel noise (a fitted model brings its own; 0 stands beside it).
    pub fn pixels(&self) -> f64 {
        match self {
            Noise::Pixels(px) => *px,
            Noise::Fitted(_) => 0.0,
        }
    }

    pub fn fitted(&self) -> Option<std::sync::Arc<sweeppose_core::synth::detector::DetectorModel>> {
        match self {
            Noise::Pixels(_) => None,
            Noise::Fitted(m) => Some(m.clone()),
        }
    }
}

/// Parses `--noise`: a non-negative number of pixels, or `fitted:FILE`,
/// read and checked here so that a bad file stops before any work.
pub fn parse_noise(s: &str) -> Result<Noise, String> {
    if let Some(path) = s.strip_prefix("fitted:") {
        let model = sweeppose_eval::detector_fit::read_model(std::path::Path::new(path))
            .map_err(|e| e.to_string())?;
        return Ok(Noise::Fitted(std::sync::Arc::new(model)));
    }
    match s.parse::<f64>() {
        Ok(px) if px >= 0.0 && px.is_finite() => Ok(Noise::Pixels(px)),
        _ => Err(format!("'{s}' is neither a non-negative number of pixels nor fitted:FILE")),
    }
}

pub fn parse_range(s: &str) -> Result<std::ops::RangeInclusive<u64>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not A..B"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("'{s}': bad start"))?;
    let b: u64 = b.trim().trim_start_matches('=').parse().map_err(|_| format!("'{s}': bad end"))?;
    if b < a {
        return Err(format!("'{s}': end before start"));
    }
    Ok(a..=b)
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{s}': bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{s}': bad height"))?;
    if w == 0 || h == 0 {
        return Err(format!("'{s}': size must be positive"));
    }
    Ok((w, h))
}

/// Parses a floor rectangle `X0..X1,Y0..Y1` in world mm.
pub fn parse_region(s: &str) -> Result<sweeppose_core::synth::scene::GroundRegion, String> {
    let bad = || format!("'{s}' is not X0..X1,Y0..Y1 (mm, X0 < X1, Y0 < Y1)");
    let axis = |t: &str| -> Result<[f64; 2], String> {
        let (a, b) = t.split_once("..").ok_or_else(bad)?;
        let a: f64 = a.trim().parse().map_err(|_| bad())?;
        let b: f64 = b.trim().parse().map_err(|_| bad())?;
        if a.is_finite() && b.is_finite() && a < b { Ok([a, b]) } else { Err(bad()) }
    };
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    Ok(sweeppose_core::synth::scene::GroundRegion { x: axis(x)?, y: axis(y)? })
}

pub fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("'{s}' is not a positive number")),
    }
}

pub fn parse_range_mm(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not A..B"))?;
    let a: f64 = a.trim().parse().map_err(|_| format!("'{s}': bad start"))?;
    let b: f64 = b.trim().parse().map_err(|_| format!("'{s}': bad end"))?;
    if !(a > 0.0 && b > a && b.is_finite()) {
        return Err(format!("'{s}': need 0 < A < B"));
    }
    Ok([a, b])
}

pub fn parse_sigmas(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("'{s}' is not P,J"))?;
    let p: f64 = a.trim().parse().map_err(|_| format!("'{s}': bad person sigma"))?;
    let j: f64 = b.trim().parse().map_err(|_| format!("'{s}': bad joint sigma"))?;
    if p > 0.0 && j > 0.0 && p.is_finite() && j.is_finite() {
        Ok([p, j])
    } else {
        Err(format!("'{s}': sigmas must be positive"))
    }
}

/// A kernel by name (`--kernel`, `--compare-kernel`).
pub fn parse_kernel(s: &str) -> Result<sweeppose_core::nets::Kernel, String> {
    use sweeppose_core::nets::Kernel;
    Kernel::from_name(s).ok_or_else(|| {
        format!("unknown kernel '{s}' (kernels: {})", Kernel::ALL.map(|k| k.name()).join(", "))
    })
}
