//! Colour spaces: the working space the tracer carries light in (ACEScg, AP1 primaries),
//! the output spaces, the gamut mapping between them and the display view transforms.
//!
//! Thin-film colours are saturated: in linear Rec.709 many have a negative channel, which a
//! path tracer multiplying throughputs turns into negative light. AP1 contains them (and
//! every sRGB input), so light stays non-negative until the one conversion at output
//! (`image_out`), where anything outside the output gamut is mapped in by [`gamut`].

pub mod agx;
pub mod gamut;
pub mod lut3d;
pub mod spaces;

pub use gamut::{desaturate_to_gamut, film_pair_to_gamut};
pub use spaces::{
    ap1_to_rec709, rec709_to_ap1, Chromaticities, AP1, AP1_LUMINANCE, M3, REC2020, REC709,
    REC709_LUMINANCE,
};
