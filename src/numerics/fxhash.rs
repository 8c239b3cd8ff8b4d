//! [`FxHasher`]: the hasher of the maps whose keys are a few integers.

/// [`FxHasher`] as the hasher of a map.
pub type Fx = std::hash::BuildHasherDefault<FxHasher>;

/// A small multiplicative hasher for maps keyed by short lists of integers (product
/// forms' shapes and frequencies, time-scaling instants by their bits): a few
/// instructions per word where the standard hasher (SipHash, built against collision
/// attacks that these keys cannot mount) takes about a hundred.
#[derive(Default)]
pub struct FxHasher(u64);

impl std::hash::Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64);
    }

    fn write_u16(&mut self, x: u16) {
        self.write_u64(x as u64);
    }

    fn write_i32(&mut self, x: i32) {
        self.write_u64(x as u32 as u64);
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}
