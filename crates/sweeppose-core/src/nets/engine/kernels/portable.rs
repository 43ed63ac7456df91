//! The portable kernel: plain loops the compiler vectorises for whatever
//! target it builds for. It is the reference the others are tested against.

use super::Block;

/// Rows per block.
pub(super) const MR: usize = 4;
/// Output channels per block (the fp32 packing's width).
const NR: usize = 32;

/// # Safety
/// `block`'s pointers must be valid for `rows ≤ MR` rows at every listed
/// tap, with f32 inputs and weights packed `NR` wide.
pub(super) unsafe fn block(block: &Block, rows: usize) {
    let mut acc = [[0.0f32; NR]; MR];
    let src = block.src.cast::<f32>();
    for &(off, w) in &block.taps[..block.ntaps] {
        let w = w.cast::<f32>();
        for c in 0..block.steps {
            // SAFETY: the caller's contract.
            let wc = unsafe { std::slice::from_raw_parts(w.add(c * NR), NR) };
            for (r, acc) in acc.iter_mut().enumerate().take(rows) {
                let at = (r as isize + off) * block.src_stride as isize + c as isize;
                let x = unsafe { *src.offset(at) };
                for (a, w) in acc.iter_mut().zip(wc) {
                    *a += x * w;
                }
            }
        }
    }
    for (r, acc) in acc.iter().enumerate().take(rows) {
        for (n, a) in acc.iter().enumerate() {
            let mut y = a + unsafe { *block.bias.add(n) };
            if block.relu {
                y = y.max(0.0);
            }
            let at = r * block.dst_stride + n;
            if !block.residual.is_null() {
                y += unsafe { *block.residual.add(at) };
            }
            unsafe { *block.dst.add(at) = y };
        }
    }
}
