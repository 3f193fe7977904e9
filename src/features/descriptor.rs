//! The 256-bit binary descriptor shared by ORB, the vocabulary and the database.

use crate::error::{Error, Result};

/// Number of bytes in an ORB descriptor (256 bits).
pub const DESCRIPTOR_BYTES: usize = 32;

/// A 256-bit binary descriptor (ORB's steered BRIEF), stored as 32 bytes in OpenCV's bit order:
/// bit `j` of byte `i` is the result of test `8·i + j`.
///
/// The type is 32-byte aligned so that a `Vec<Descriptor>` can be read four `u64` words at a
/// time; [`hamming`](Self::hamming) compiles to four `popcnt`s. It is plain old data
/// (`bytemuck::Pod`: `#[repr(C)]` around 32 bytes, no padding, every bit pattern valid), so
/// descriptor arrays are read from and written to files as bytes.
#[derive(
    Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, bytemuck::Pod, bytemuck::Zeroable,
)]
#[repr(C, align(32))]
pub struct Descriptor(pub [u8; DESCRIPTOR_BYTES]);

impl std::fmt::Debug for Descriptor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Descriptor(")?;
        for b in &self.0 {
            write!(f, "{b:02x}")?;
        }
        write!(f, ")")
    }
}

/// With the `serde` feature: serialised as its 32 bytes (`serialize_bytes`: a length and the
/// bytes in bincode, an array of numbers in JSON); deserialising refuses any other length.
#[cfg(feature = "serde")]
impl serde::Serialize for Descriptor {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_bytes(&self.0)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Descriptor {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        /// Accepts bytes (bincode, other binary formats) or a sequence of numbers (JSON).
        struct Bytes;
        impl<'de> serde::de::Visitor<'de> for Bytes {
            type Value = Descriptor;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{DESCRIPTOR_BYTES} bytes")
            }
            fn visit_bytes<E: serde::de::Error>(
                self,
                v: &[u8],
            ) -> std::result::Result<Descriptor, E> {
                Descriptor::from_slice(v).map_err(E::custom)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<Descriptor, A::Error> {
                let mut bytes = [0u8; DESCRIPTOR_BYTES];
                let mut got = 0usize;
                while let Some(b) = seq.next_element::<u8>()? {
                    if got == DESCRIPTOR_BYTES {
                        // Counting the rest would read a hostile length to its end.
                        return Err(serde::de::Error::custom(format!(
                            "a descriptor has {DESCRIPTOR_BYTES} bytes, got more"
                        )));
                    }
                    bytes[got] = b;
                    got += 1;
                }
                if got != DESCRIPTOR_BYTES {
                    return Err(serde::de::Error::invalid_length(got, &self));
                }
                Ok(Descriptor(bytes))
            }
        }
        deserializer.deserialize_bytes(Bytes)
    }
}

impl Descriptor {
    /// A descriptor from a byte slice; fails with [`Error::DescriptorLength`] unless it is
    /// exactly 32 bytes long.
    pub fn from_slice(bytes: &[u8]) -> Result<Self> {
        let array: [u8; DESCRIPTOR_BYTES] =
            bytes.try_into().map_err(|_| Error::DescriptorLength {
                expected: DESCRIPTOR_BYTES,
                got: bytes.len(),
            })?;
        Ok(Self(array))
    }

    /// Splits a flat row-major buffer of `n × 32` bytes (OpenCV's descriptor `Mat`) into
    /// descriptors; fails if its length is not a multiple of 32.
    pub fn from_rows(bytes: &[u8]) -> Result<Vec<Self>> {
        if !bytes.len().is_multiple_of(DESCRIPTOR_BYTES) {
            return Err(Error::DescriptorLength {
                expected: DESCRIPTOR_BYTES,
                got: bytes.len() % DESCRIPTOR_BYTES,
            });
        }
        Ok(bytes
            .chunks_exact(DESCRIPTOR_BYTES)
            .map(|c| Self(c.try_into().expect("chunk of 32")))
            .collect())
    }

    /// The descriptor as four little-endian 64-bit words.
    #[inline]
    pub fn words(&self) -> [u64; 4] {
        let b = &self.0;
        std::array::from_fn(|i| u64::from_le_bytes(b[8 * i..8 * i + 8].try_into().unwrap()))
    }

    /// Hamming distance: the number of differing bits, 0..=256.
    #[inline]
    pub fn hamming(&self, other: &Self) -> u32 {
        let (a, b) = (self.words(), other.words());
        (a[0] ^ b[0]).count_ones()
            + (a[1] ^ b[1]).count_ones()
            + (a[2] ^ b[2]).count_ones()
            + (a[3] ^ b[3]).count_ones()
    }

    /// Bit `i` (0..256) in OpenCV's order.
    #[inline]
    pub fn bit(&self, i: usize) -> bool {
        self.0[i / 8] >> (i % 8) & 1 == 1
    }

    /// The raw bytes.
    pub fn as_bytes(&self) -> &[u8; DESCRIPTOR_BYTES] {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hamming_counts_bits() {
        let a = Descriptor([0; 32]);
        let mut b = Descriptor([0; 32]);
        assert_eq!(a.hamming(&b), 0);
        b.0[0] = 0b1011;
        b.0[31] = 0xff;
        assert_eq!(a.hamming(&b), 11);
        assert_eq!(a.hamming(&Descriptor([0xff; 32])), 256);
        assert!(b.bit(0) && b.bit(1) && !b.bit(2) && b.bit(3) && b.bit(255));
    }

    #[test]
    fn wrong_lengths_are_typed_errors() {
        assert!(matches!(
            Descriptor::from_slice(&[0; 31]),
            Err(Error::DescriptorLength {
                expected: 32,
                got: 31
            })
        ));
        assert!(Descriptor::from_rows(&[0; 65]).is_err());
        assert_eq!(Descriptor::from_rows(&[0; 64]).unwrap().len(), 2);
    }
}
