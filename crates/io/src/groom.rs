//! [`Groom`]: strands plus the optional per-strand attributes that hair formats carry
//! (colour, width, root UV), so writers take one value.

use crate::color::{convert_rgb, ColorSpace};
use crate::IoError;
use strandhead_geom::StrandSet;

/// Per-strand colours with their colour space stated explicitly.
#[derive(Clone, Debug, PartialEq)]
pub struct StrandColors {
    /// One RGB triple per strand.
    pub rgb: Vec<[f32; 3]>,
    /// How `rgb` is encoded; writers convert (USD wants linear).
    pub space: ColorSpace,
}

impl StrandColors {
    /// The colours in `space`.
    pub fn to_space(&self, space: ColorSpace) -> Vec<[f32; 3]> {
        self.rgb.iter().map(|&c| convert_rgb(c, self.space, space)).collect()
    }
}

/// A strand set with optional per-strand attributes. Every attribute that is present has
/// exactly one entry per strand (empty strands included).
///
/// ```
/// use strandhead_io::{ColorSpace, Groom, StrandColors};
/// use strandhead_geom::StrandSet;
/// use glam::Vec3;
/// let mut s = StrandSet::new();
/// s.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.05)]);
/// let mut g = Groom::new(s);
/// g.colors = Some(StrandColors { rgb: vec![[0.3, 0.2, 0.1]], space: ColorSpace::Srgb });
/// g.widths = Some(vec![8e-5]);
/// g.validate("example").unwrap();
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Groom {
    /// The polylines, root first.
    pub strands: StrandSet,
    /// Per-strand colour.
    pub colors: Option<StrandColors>,
    /// Per-strand width (diameter) in metres.
    pub widths: Option<Vec<f32>>,
    /// Per-strand root position on the scalp UV map.
    pub root_uv: Option<Vec<[f32; 2]>>,
}

impl Groom {
    /// A groom with no attributes.
    pub fn new(strands: StrandSet) -> Self {
        Self { strands, colors: None, widths: None, root_uv: None }
    }

    /// Checks attribute lengths and that every value is finite; `file` names the output
    /// in the error.
    pub fn validate(&self, file: &str) -> Result<(), IoError> {
        self.problem().map_or(Ok(()), |m| Err(IoError::invalid(file, m)))
    }

    /// What is wrong with the attributes, in words, or `None`.
    pub(crate) fn problem(&self) -> Option<String> {
        let n = self.strands.num_strands();
        let check_len = |what: &str, len: usize| {
            if len != n {
                Some(format!("{what} has {len} entries but there are {n} strands"))
            } else {
                None
            }
        };
        if let Some(c) = &self.colors {
            if let Some(m) = check_len("colors", c.rgb.len()) {
                return Some(m);
            }
            // Checked after conversion too: huge sRGB values overflow to infinity in linear.
            let bad =
                |v: &[f32; 3]| v.iter().chain(&convert_rgb(*v, c.space, ColorSpace::Linear)).any(|x| !x.is_finite());
            if let Some(i) = c.rgb.iter().position(bad) {
                return Some(format!("colour of strand {i} is not finite (in linear RGB)"));
            }
        }
        if let Some(w) = &self.widths {
            if let Some(m) = check_len("widths", w.len()) {
                return Some(m);
            }
            if let Some(i) = w.iter().position(|x| !x.is_finite() || *x < 0.0) {
                return Some(format!("width of strand {i} is negative or not finite"));
            }
        }
        if let Some(uv) = &self.root_uv {
            if let Some(m) = check_len("root_uv", uv.len()) {
                return Some(m);
            }
            if let Some(i) = uv.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
                return Some(format!("root UV of strand {i} is not finite"));
            }
        }
        if let Err(e) = self.strands.check_finite() {
            return Some(e.to_string());
        }
        None
    }

    /// The strands (and their attributes) for which `keep` is true, in order.
    pub fn filter(&self, mut keep: impl FnMut(usize) -> bool) -> Groom {
        let mask: Vec<bool> = (0..self.strands.num_strands()).map(&mut keep).collect();
        let idx: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
        let strands = self.strands.filter(|i, _| mask[i]);
        fn pick<T: Copy>(v: &[T], idx: &[usize]) -> Vec<T> {
            idx.iter().map(|&i| v[i]).collect()
        }
        Groom {
            strands,
            colors: self.colors.as_ref().map(|c| StrandColors { rgb: pick(&c.rgb, &idx), space: c.space }),
            widths: self.widths.as_ref().map(|w| pick(w, &idx)),
            root_uv: self.root_uv.as_ref().map(|uv| pick(uv, &idx)),
        }
    }
}

impl From<StrandSet> for Groom {
    fn from(s: StrandSet) -> Self {
        Groom::new(s)
    }
}
