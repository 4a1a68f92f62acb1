//! xorshift64* + Box-Muller: reproducible random matrices without a rand dependency, shared by
//! the property tests and the benches (`#[path]`-included by `benches/msr.rs`).

// Each includer uses its own subset.
#![allow(dead_code)]

use stance::linalg::Mat;

pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    pub fn mat(&mut self, r: usize, c: usize) -> Mat {
        Mat::from_fn(r, c, |_, _| self.normal())
    }
    pub fn orthogonal(&mut self, n: usize) -> Mat {
        self.mat(n, n).qr().compute_Q()
    }
}
