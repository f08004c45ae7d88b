//! ARGoS's colours (`CColor`): the LEDs a Lua script sets and the colour of a light entity,
//! read from a name or from `r,g,b,a` as `CColor::Set(string)` reads them, so that a script and
//! an experiment file name colours the same way.

use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

/// A colour's red, green and blue (ARGoS's alpha plays no part in anything simulated). Three
/// bytes, any a valid value: it lies in the LEDs' setting and the camera's reading as it is.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, FromBytes, Serialize, Deserialize)]
pub struct Rgb(pub u8, pub u8, pub u8);

// SAFETY: three bytes, no pointer.
#[cfg(feature = "ipc")]
unsafe impl iceoryx2::prelude::ZeroCopySend for Rgb {}

impl Rgb {
    /// ARGoS's `CColor::BLACK`: an LED switched off, which no camera sees.
    pub const BLACK: Rgb = Rgb(0, 0, 0);

    /// `CColor::Set(string)`: one of ARGoS's colour names, or four numbers `r,g,b,a` of at
    /// most 255 each; the error says which of the two the text is not.
    pub fn from_argos(text: &str) -> Result<Rgb, String> {
        Ok(match text {
            "black" => Rgb(0, 0, 0),
            "white" => Rgb(255, 255, 255),
            "red" => Rgb(255, 0, 0),
            "green" => Rgb(0, 255, 0),
            "blue" => Rgb(0, 0, 255),
            "magenta" => Rgb(255, 0, 255),
            "cyan" => Rgb(0, 255, 255),
            "yellow" => Rgb(255, 255, 0),
            "orange" => Rgb(255, 140, 0),
            "brown" => Rgb(165, 42, 42),
            "purple" => Rgb(160, 32, 240),
            "gray10" => Rgb(26, 26, 26),
            "gray20" => Rgb(51, 51, 51),
            "gray30" => Rgb(77, 77, 77),
            "gray40" => Rgb(102, 102, 102),
            "gray50" => Rgb(127, 127, 127),
            "gray60" => Rgb(153, 153, 153),
            "gray70" => Rgb(179, 179, 179),
            "gray80" => Rgb(204, 204, 204),
            "gray90" => Rgb(229, 229, 229),
            other => {
                let values: Option<Vec<u16>> =
                    other.split(',').map(|p| p.trim().parse().ok()).collect();
                match values {
                    Some(v) if v.len() == 4 && v.iter().all(|&c| c <= 255) => {
                        Rgb(v[0] as u8, v[1] as u8, v[2] as u8)
                    }
                    _ => {
                        return Err(format!("`{other}` is neither a colour name nor r,g,b,a"));
                    }
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_numbers_are_argos_s() {
        assert_eq!(Rgb::from_argos("yellow"), Ok(Rgb(255, 255, 0)));
        assert_eq!(Rgb::from_argos("gray90"), Ok(Rgb(229, 229, 229)));
        assert_eq!(Rgb::from_argos("1, 2, 3, 255"), Ok(Rgb(1, 2, 3)));
        for bad in ["1,2,3", "1,2,3,256", "Yellow", ""] {
            let e = Rgb::from_argos(bad).unwrap_err();
            assert!(e.contains("neither a colour name nor r,g,b,a"), "{e}");
        }
    }
}
