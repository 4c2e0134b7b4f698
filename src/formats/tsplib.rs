//! TSPLIB instances (Reinelt's format): text in, a symmetric TSP instance out, with TSPLIB's
//! own distance functions and rounding. Pure: the caller reads the file.
//!
//! Supported: TYPE TSP; EDGE_WEIGHT_TYPE EUC_2D, CEIL_2D, ATT, GEO, MAN_2D, MAX_2D, EUC_3D and
//! EXPLICIT (FULL_MATRIX, UPPER_ROW, LOWER_ROW, UPPER_DIAG_ROW, LOWER_DIAG_ROW). Written here
//! rather than taken from a crate because the rounding rules are the point: every length this
//! project reports against a TSPLIB optimum goes through them.

use crate::plan::aco::Costs;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum TsplibError {
    #[error("line {line}: {message}")]
    At { line: usize, message: String },
    #[error("{0}")]
    Missing(String),
}

fn at(line: usize, message: impl Into<String>) -> TsplibError {
    TsplibError::At {
        line,
        message: message.into(),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeWeightType {
    Euc2d,
    Ceil2d,
    Att,
    Geo,
    Man2d,
    Max2d,
    Euc3d,
    Explicit,
}

impl EdgeWeightType {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "EUC_2D" => Self::Euc2d,
            "CEIL_2D" => Self::Ceil2d,
            "ATT" => Self::Att,
            "GEO" => Self::Geo,
            "MAN_2D" => Self::Man2d,
            "MAX_2D" => Self::Max2d,
            "EUC_3D" => Self::Euc3d,
            "EXPLICIT" => Self::Explicit,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MatrixFormat {
    Full,
    UpperRow,
    LowerRow,
    UpperDiagRow,
    LowerDiagRow,
}

/// A parsed instance. Distances are TSPLIB's integers, held as f64.
#[derive(Clone, Debug)]
pub struct Instance {
    pub name: String,
    pub dimension: usize,
    pub edge_weight_type: EdgeWeightType,
    /// Node coordinates (x, y, z), node i of the file at index i − 1.
    coords: Vec<[f64; 3]>,
    /// Explicit weights, or GEO distances computed once (they cost trigonometry).
    matrix: Option<Vec<f64>>,
}

/// TSPLIB's nint: round half up.
fn nint(x: f64) -> f64 {
    (x + 0.5).floor()
}

/// GEO coordinates are DDD.MM (degrees, minutes); TSPLIB's reference code truncates the
/// degrees and reads the rest as minutes.
fn geo_radians(x: f64) -> f64 {
    // TSPLIB's truncated π, not f64's: the published optima use it.
    #[allow(clippy::approx_constant)]
    const PI: f64 = 3.141592;
    let deg = x.trunc();
    let min = x - deg;
    PI * (deg + 5.0 * min / 3.0) / 180.0
}

fn geo_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    const RRR: f64 = 6378.388;
    let (lat_a, lon_a) = (geo_radians(a[0]), geo_radians(a[1]));
    let (lat_b, lon_b) = (geo_radians(b[0]), geo_radians(b[1]));
    let q1 = (lon_a - lon_b).cos();
    let q2 = (lat_a - lat_b).cos();
    let q3 = (lat_a + lat_b).cos();
    (RRR * (0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3))
        .clamp(-1.0, 1.0)
        .acos()
        + 1.0)
        .trunc()
}

impl Instance {
    /// TSPLIB distance between nodes `i` and `j` (0-based).
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        if let Some(m) = &self.matrix {
            return m[i * self.dimension + j];
        }
        if i == j {
            return 0.0;
        }
        let (a, b) = (self.coords[i], self.coords[j]);
        let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        match self.edge_weight_type {
            EdgeWeightType::Euc2d => nint((dx * dx + dy * dy).sqrt()),
            EdgeWeightType::Euc3d => nint((dx * dx + dy * dy + dz * dz).sqrt()),
            EdgeWeightType::Ceil2d => (dx * dx + dy * dy).sqrt().ceil(),
            EdgeWeightType::Man2d => nint(dx.abs() + dy.abs()),
            EdgeWeightType::Max2d => nint(dx.abs()).max(nint(dy.abs())),
            EdgeWeightType::Att => {
                let r = ((dx * dx + dy * dy) / 10.0).sqrt();
                let t = nint(r);
                if t < r { t + 1.0 } else { t }
            }
            EdgeWeightType::Geo => geo_distance(a, b),
            // Explicit instances always carry a matrix.
            EdgeWeightType::Explicit => 0.0,
        }
    }

    /// Length of a closed tour given as 0-based node indices.
    pub fn tour_length(&self, order: &[usize]) -> f64 {
        let n = order.len();
        (0..n)
            .map(|i| self.distance(order[i], order[(i + 1) % n]))
            .sum()
    }
}

impl Costs for Instance {
    fn len(&self) -> usize {
        self.dimension
    }
    fn cost(&self, from: usize, to: usize) -> f64 {
        self.distance(from, to)
    }
    fn is_symmetric(&self) -> bool {
        // TYPE TSP is symmetric by definition; explicit matrices were checked when parsed.
        true
    }
}

fn number(line: usize, s: &str, what: &str) -> Result<f64, TsplibError> {
    let v: f64 = s
        .parse()
        .map_err(|_| at(line, format!("{what} {s:?} is not a number")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(at(line, format!("{what} {s:?} is not finite")))
    }
}

/// Parse a TSPLIB file's text.
pub fn parse(text: &str) -> Result<Instance, TsplibError> {
    let mut name = String::new();
    let mut dimension: Option<usize> = None;
    let mut kind: Option<EdgeWeightType> = None;
    let mut format: Option<MatrixFormat> = None;
    let mut coords: Option<Vec<Option<[f64; 3]>>> = None;
    let mut weights: Option<Vec<f64>> = None;
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    while let Some((ln, line)) = lines.next() {
        if line.is_empty() {
            continue;
        }
        if line == "EOF" {
            break;
        }
        let (key, value) = match line.split_once(':') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => (line, ""),
        };
        match key {
            "NAME" => name = value.to_string(),
            "COMMENT" => {}
            "TYPE" => {
                if value != "TSP" {
                    return Err(at(ln, format!("TYPE {value} is not supported (only TSP)")));
                }
            }
            "DIMENSION" => {
                let d: usize = value
                    .parse()
                    .map_err(|_| at(ln, format!("DIMENSION {value:?} is not a whole number")))?;
                if d == 0 {
                    return Err(at(ln, "DIMENSION must be at least 1"));
                }
                dimension = Some(d);
            }
            "EDGE_WEIGHT_TYPE" => {
                kind =
                    Some(EdgeWeightType::parse(value).ok_or_else(|| {
                        at(ln, format!("EDGE_WEIGHT_TYPE {value} is not supported"))
                    })?)
            }
            "EDGE_WEIGHT_FORMAT" => {
                format = Some(match value {
                    "FULL_MATRIX" => MatrixFormat::Full,
                    "UPPER_ROW" => MatrixFormat::UpperRow,
                    "LOWER_ROW" => MatrixFormat::LowerRow,
                    "UPPER_DIAG_ROW" => MatrixFormat::UpperDiagRow,
                    "LOWER_DIAG_ROW" => MatrixFormat::LowerDiagRow,
                    "FUNCTION" => continue,
                    _ => {
                        return Err(at(
                            ln,
                            format!("EDGE_WEIGHT_FORMAT {value} is not supported"),
                        ));
                    }
                })
            }
            "NODE_COORD_TYPE" | "DISPLAY_DATA_TYPE" | "CAPACITY" => {}
            "NODE_COORD_SECTION" => {
                let d = dimension.ok_or_else(|| at(ln, "NODE_COORD_SECTION before DIMENSION"))?;
                let three = kind == Some(EdgeWeightType::Euc3d);
                let mut seen = vec![None; d];
                let mut last = ln;
                for _ in 0..d {
                    let (ln, row) =
                        next_data_line(&mut lines, last, "a node of NODE_COORD_SECTION")?;
                    last = ln;
                    let f: Vec<&str> = row.split_whitespace().collect();
                    let want = if three { 4 } else { 3 };
                    if f.len() != want {
                        return Err(at(
                            ln,
                            format!(
                                "expected {want} fields (id and coordinates), found {}",
                                f.len()
                            ),
                        ));
                    }
                    let id: usize = f[0]
                        .parse()
                        .map_err(|_| at(ln, format!("node id {:?} is not a whole number", f[0])))?;
                    if id == 0 || id > d {
                        return Err(at(ln, format!("node id {id} is outside 1..={d}")));
                    }
                    if seen[id - 1].is_some() {
                        return Err(at(ln, format!("node {id} appears twice")));
                    }
                    let x = number(ln, f[1], "coordinate")?;
                    let y = number(ln, f[2], "coordinate")?;
                    let z = if three {
                        number(ln, f[3], "coordinate")?
                    } else {
                        0.0
                    };
                    seen[id - 1] = Some([x, y, z]);
                }
                coords = Some(seen);
            }
            "EDGE_WEIGHT_SECTION" => {
                let d = dimension.ok_or_else(|| at(ln, "EDGE_WEIGHT_SECTION before DIMENSION"))?;
                let f = format
                    .ok_or_else(|| at(ln, "EDGE_WEIGHT_SECTION without EDGE_WEIGHT_FORMAT"))?;
                let count = match f {
                    MatrixFormat::Full => d * d,
                    MatrixFormat::UpperRow | MatrixFormat::LowerRow => d * (d - 1) / 2,
                    MatrixFormat::UpperDiagRow | MatrixFormat::LowerDiagRow => d * (d + 1) / 2,
                };
                let mut values = Vec::with_capacity(count);
                let mut last = ln;
                while values.len() < count {
                    let (l, row) = next_data_line(&mut lines, last, "edge weights")?;
                    last = l;
                    for t in row.split_whitespace() {
                        if values.len() == count {
                            return Err(at(
                                l,
                                format!("more than the {count} edge weights expected"),
                            ));
                        }
                        let v = number(l, t, "edge weight")?;
                        if v < 0.0 {
                            return Err(at(l, format!("edge weight {t} is negative")));
                        }
                        values.push(v);
                    }
                }
                weights = Some(expand(d, f, &values, last)?);
            }
            "DISPLAY_DATA_SECTION" | "FIXED_EDGES_SECTION" | "TOUR_SECTION" => {
                return Err(at(ln, format!("{key} is not supported")));
            }
            _ => return Err(at(ln, format!("unknown keyword {key:?}"))),
        }
    }
    let dimension = dimension.ok_or_else(|| TsplibError::Missing("no DIMENSION".into()))?;
    let kind = kind.ok_or_else(|| TsplibError::Missing("no EDGE_WEIGHT_TYPE".into()))?;
    let mut inst = Instance {
        name,
        dimension,
        edge_weight_type: kind,
        coords: Vec::new(),
        matrix: None,
    };
    if kind == EdgeWeightType::Explicit {
        inst.matrix =
            Some(weights.ok_or_else(|| TsplibError::Missing("no EDGE_WEIGHT_SECTION".into()))?);
    } else {
        let c = coords.ok_or_else(|| TsplibError::Missing("no NODE_COORD_SECTION".into()))?;
        inst.coords = c.into_iter().map(|p| p.unwrap_or([0.0; 3])).collect();
        if kind == EdgeWeightType::Geo {
            let n = dimension;
            let m = (0..n * n).map(|x| inst.distance(x / n, x % n)).collect();
            inst.matrix = Some(m);
        }
    }
    Ok(inst)
}

fn next_data_line<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    after: usize,
    what: &str,
) -> Result<(usize, &'a str), TsplibError> {
    for (ln, l) in lines.by_ref() {
        if l.is_empty() {
            continue;
        }
        if l == "EOF" {
            return Err(at(ln, format!("EOF where {what} was expected")));
        }
        return Ok((ln, l));
    }
    Err(at(
        after,
        format!("the file ends where {what} was expected"),
    ))
}

/// The explicit weights as a full symmetric matrix.
fn expand(d: usize, f: MatrixFormat, v: &[f64], line: usize) -> Result<Vec<f64>, TsplibError> {
    let mut m = vec![0.0; d * d];
    let mut it = v.iter().copied();
    let mut put = |i: usize, j: usize, w: f64| {
        m[i * d + j] = w;
        m[j * d + i] = w;
    };
    match f {
        MatrixFormat::Full => {
            for i in 0..d {
                for j in 0..d {
                    let w = it.next().unwrap_or(0.0);
                    if j >= i {
                        put(i, j, w);
                    }
                }
            }
        }
        MatrixFormat::UpperRow => {
            (0..d).for_each(|i| (i + 1..d).for_each(|j| put(i, j, it.next().unwrap_or(0.0))))
        }
        MatrixFormat::UpperDiagRow => {
            (0..d).for_each(|i| (i..d).for_each(|j| put(i, j, it.next().unwrap_or(0.0))))
        }
        MatrixFormat::LowerRow => {
            (0..d).for_each(|i| (0..i).for_each(|j| put(i, j, it.next().unwrap_or(0.0))))
        }
        MatrixFormat::LowerDiagRow => {
            (0..d).for_each(|i| (0..=i).for_each(|j| put(i, j, it.next().unwrap_or(0.0))))
        }
    }
    if f == MatrixFormat::Full {
        for i in 0..d {
            for j in i + 1..d {
                if v[i * d + j] != v[j * d + i] {
                    return Err(at(
                        line,
                        format!(
                            "FULL_MATRIX is not symmetric at nodes {} and {}",
                            i + 1,
                            j + 1
                        ),
                    ));
                }
            }
        }
    }
    for i in 0..d {
        m[i * d + i] = 0.0;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two(kind: &str, a: (f64, f64), b: (f64, f64)) -> f64 {
        let text = format!(
            "NAME : t\nTYPE : TSP\nDIMENSION : 2\nEDGE_WEIGHT_TYPE : {kind}\nNODE_COORD_SECTION\n1 {} {}\n2 {} {}\nEOF\n",
            a.0, a.1, b.0, b.1
        );
        parse(&text).expect("parses").distance(0, 1)
    }

    #[test]
    fn euc_2d_rounds_to_nearest() {
        assert_eq!(two("EUC_2D", (0.0, 0.0), (3.0, 4.4)), 5.0); // 5.46
        assert_eq!(two("EUC_2D", (0.0, 0.0), (3.0, 4.7)), 6.0); // 5.58
        assert_eq!(two("EUC_2D", (0.0, 0.0), (0.0, 2.5)), 3.0); // half up
    }

    #[test]
    fn ceil_2d_rounds_up() {
        assert_eq!(two("CEIL_2D", (0.0, 0.0), (3.0, 4.1)), 6.0); // 5.08
        assert_eq!(two("CEIL_2D", (0.0, 0.0), (3.0, 4.0)), 5.0);
    }

    #[test]
    fn att_is_pseudo_euclidean() {
        // sqrt(100 / 10) = 3.16: nint 3 < 3.16, so 4.
        assert_eq!(two("ATT", (0.0, 0.0), (10.0, 0.0)), 4.0);
        // sqrt(1000 / 10) = 10 exactly.
        assert_eq!(two("ATT", (0.0, 0.0), (0.0, 31.622776601683793)), 10.0);
    }

    #[test]
    fn geo_uses_degrees_and_minutes() {
        // Reference values computed with TSPLIB's formula in Python, outside this code:
        // (38.24, 20.42) – (39.57, 26.15), ulysses' first two cities: 509.
        assert_eq!(two("GEO", (38.24, 20.42), (39.57, 26.15)), 509.0);
        // Minutes, not decimals: 10.30 is 10°30' = 10.5°, about 55.6 km from 10.00 on a meridian.
        assert_eq!(two("GEO", (10.0, 0.0), (10.30, 0.0)), 56.0);
    }

    #[test]
    fn explicit_lower_diag_row() {
        let text = "NAME: m\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: LOWER_DIAG_ROW\nEDGE_WEIGHT_SECTION\n0\n5 0\n7 9 0\nEOF\n";
        let i = parse(text).expect("parses");
        assert_eq!(
            (i.distance(0, 1), i.distance(2, 0), i.distance(1, 2)),
            (5.0, 7.0, 9.0)
        );
        assert_eq!(i.tour_length(&[0, 1, 2]), 21.0);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let bad = "NAME : t\nTYPE : TSP\nDIMENSION : 2\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 x 1\nEOF\n";
        assert_eq!(
            parse(bad).unwrap_err().to_string(),
            "line 7: coordinate \"x\" is not a number"
        );
        let short = "NAME : t\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n";
        assert!(
            parse(short)
                .unwrap_err()
                .to_string()
                .starts_with("line 6: the file ends")
        );
        let kind = "NAME : t\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : SPHERE\n";
        assert_eq!(
            parse(kind).unwrap_err().to_string(),
            "line 3: EDGE_WEIGHT_TYPE SPHERE is not supported"
        );
        let dup = "DIMENSION : 2\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n1 1 1\n";
        assert_eq!(
            parse(dup).unwrap_err().to_string(),
            "line 5: node 1 appears twice"
        );
        assert_eq!(
            parse("DIMENSION : 2\n").unwrap_err().to_string(),
            "no EDGE_WEIGHT_TYPE"
        );
    }
}
