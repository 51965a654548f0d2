//! The element type of observation bytes, one definition for the
//! environment that writes them, the wire that carries them and the trainer
//! that reads them.

/// Element type of an observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObsDtype {
    /// Pixels, 0..=255.
    U8,
    /// Little-endian f32 (written with `to_le_bytes`).
    F32,
}

impl ObsDtype {
    /// Bytes per element.
    pub const fn size(self) -> usize {
        match self {
            ObsDtype::U8 => 1,
            ObsDtype::F32 => 4,
        }
    }

    /// The code a reply header carries (`wire::ReplyHeader::obs_dtype`).
    pub const fn code(self) -> u32 {
        match self {
            ObsDtype::U8 => 0,
            ObsDtype::F32 => 1,
        }
    }

    /// The inverse of [`ObsDtype::code`]; `None` for an unknown code.
    pub const fn from_code(code: u32) -> Option<ObsDtype> {
        match code {
            0 => Some(ObsDtype::U8),
            1 => Some(ObsDtype::F32),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_sizes() {
        for d in [ObsDtype::U8, ObsDtype::F32] {
            assert_eq!(ObsDtype::from_code(d.code()), Some(d));
        }
        assert_eq!(ObsDtype::from_code(2), None);
        assert_eq!((ObsDtype::U8.size(), ObsDtype::F32.size()), (1, 4));
    }
}
