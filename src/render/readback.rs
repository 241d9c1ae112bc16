//! Host side of a frame read-back: the shader's RGBA8 + id pixels into RGB
//! images and id masks.

/// Splits RGBA8 + id pixels (`src`, 4 bytes each) into RGB (3 bytes each) and
/// ids (1 byte each). Four pixels at a time as two 64-bit words: the
/// byte-by-byte loop does not vectorise and took twice as long.
pub(super) fn split_rgba_id(src: &[u8], rgb: &mut [u8], ids: &mut [u8]) {
    let mut s = src.chunks_exact(16);
    let mut r = rgb.chunks_exact_mut(12);
    let mut d = ids.chunks_exact_mut(4);
    for ((s, r), d) in (&mut s).zip(&mut r).zip(&mut d) {
        let word = |k: usize| u64::from_le_bytes(s[k..k + 8].try_into().expect("8 bytes"));
        let (a, b) = (word(0), word(8));
        // Each word is two pixels, R G B id R G B id: drop the ids.
        let ra = (a & 0xFF_FFFF) | ((a >> 8) & 0xFFFF_FF00_0000);
        let rb = (b & 0xFF_FFFF) | ((b >> 8) & 0xFFFF_FF00_0000);
        r[..8].copy_from_slice(&(ra | (rb << 48)).to_le_bytes());
        r[8..].copy_from_slice(&((rb >> 16) as u32).to_le_bytes());
        d.copy_from_slice(&[(a >> 24) as u8, (a >> 56) as u8, (b >> 24) as u8, (b >> 56) as u8]);
    }
    let rest = s.remainder().chunks_exact(4).zip(r.into_remainder().chunks_exact_mut(3)).zip(d.into_remainder());
    for ((p, c), id) in rest {
        c.copy_from_slice(&p[..3]);
        *id = p[3];
    }
}

#[cfg(test)]
mod tests {
    use super::split_rgba_id;

    /// The word-at-a-time split against the plain byte loop, for pixel
    /// counts that leave every remainder (0–3 pixels) after the groups of four.
    #[test]
    fn split_matches_the_byte_loop() {
        for n in [0usize, 1, 2, 3, 4, 5, 7, 8, 13, 640 * 3 + 3] {
            let src: Vec<u8> = (0..n * 4).map(|i| (i * 37 % 251) as u8).collect();
            let (mut rgb, mut ids) = (vec![0xAA; n * 3], vec![0xAA; n]);
            split_rgba_id(&src, &mut rgb, &mut ids);
            let want_rgb: Vec<u8> = src.chunks_exact(4).flat_map(|p| p[..3].to_vec()).collect();
            let want_ids: Vec<u8> = src.chunks_exact(4).map(|p| p[3]).collect();
            assert_eq!(rgb, want_rgb, "{n} pixels");
            assert_eq!(ids, want_ids, "{n} pixels");
        }
    }
}
