//! bf16 products: the networks' products on Intel AMX tiles, or on AVX-512 BF16's vector
//! dot products where the CPU has those and no tiles (AMD Zen 4 and 5, for one).
//!
//! [`gemm_bf16`] computes `dst = A · B` (or `dst += A · B`) with A and B rounded to bf16 (round to
//! nearest even) as they are packed, and the products summed in f32: by the tile unit's `tdpbf16ps`
//! or by `vdpbf16ps` on 512-bit vectors ([`unit`] says which this CPU uses). [`available`] says
//! whether this process may use either: for the tiles, the CPU reports AMX-TILE and AMX-BF16, the OS
//! saves their state (XCR0), and Linux granted the permission a process has to ask for; for the
//! vectors, the CPU reports AVX-512 F, BW and BF16. Everywhere else the caller keeps faer's f32
//! product (`nn::gemm` chooses).
//!
//! Each element of `dst` is one fixed sequence of instructions over K, whichever thread runs its
//! block, so the bits do not depend on the thread count (docs/method.md "Arithmetic"). The two units
//! sum a pair of products in different orders, so a bf16 run on tiles and one on vectors differ in
//! their last bits, as runs on two machines may.
//!
//! # Layout
//!
//! Both kernels read the same packed operands.
//! - `bt`: Bᵀ, `n_pad × k_pad` row-major bf16 (row n is column n of B), the tiles' left operand;
//!   for the vector kernel, pair r of row n is the `(B[2r, n], B[2r + 1, n])` it broadcasts.
//! - `av`: Aᵀ in the pair-interleaved ("VNNI") layout the tiles' right operand needs: row r holds, for
//!   every m, the pair `(A[m, 2r], A[m, 2r + 1])`; `k_pad / 2` rows of `2 · m_pad` bf16. For the
//!   vector kernel, 16 consecutive m of a row are one 512-bit register of pairs.
//!
//! The tile kernel computes `Cᵀ = Bᵀ · Aᵀ`, whose rows are `dst`'s columns: a tile row is then 16
//! consecutive floats of one column of the column-major `dst`, so tiles load and store in place.
//! The vector kernel keeps a 32 × 8 block of `dst` in 16 registers (two per column) and adds, for
//! each pair r, the products of the block's 32 pairs of A with each column's broadcast pair of B.
//!
//! Both operands are zero-padded to multiples of 32 (rows and K), so every read stays inside them,
//! and 64-byte aligned (a tile row is 64 bytes; unaligned rows measured 2–3× slower).
//!
//! # Safety
//!
//! Besides `nn::simd`'s feature dispatch, this is the library's only `unsafe` code. What each
//! block relies on:
//! - The tile instructions run only after [`unit`] returned the tiles, which checked CPUID and XCR0
//!   and obtained the XTILEDATA permission (`arch_prctl`); without it a tile instruction faults.
//!   The vector kernel runs only where CPUID reports AVX-512 F, BW and BF16 (std's detection).
//! - `ldtilecfg` is given a 64-byte configuration (palette 1, eight 16 × 64-byte tiles), and every
//!   `tileloadd`/`tilestored` reads or writes 16 rows of 64 bytes from a base and stride that lie
//!   inside the buffers: packed operands are padded to whole tiles; `dst` is written in place only
//!   for blocks wholly inside it, and through a scratch block otherwise. The vector kernel reads
//!   whole padded blocks of the packed operands and writes `dst` only under a mask of its rows.
//! - Tiles are configured and released within one call on one thread (`tilerelease` at the end), so
//!   no tile state outlives the call or crosses threads.
//! - Threads write disjoint column ranges of `dst` (split with `split_at_mut`).

// Off x86-64 the packing code has no kernel to feed (and `available` is false).
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]

use std::sync::OnceLock;

use faer::{MatMut, MatRef};

/// Block of `dst` one step of the tile kernel computes: 32 × 32 floats (four 16 × 16 tiles). The
/// vector kernel's blocks are 32 rows too.
const BLOCK: usize = 32;

/// Columns of `dst` the vector kernel holds in registers at once (two registers each); divides
/// [`BLOCK`].
const VECTOR_COLS: usize = 8;

/// Which unit runs this CPU's bf16 products.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Intel AMX: `tdpbf16ps` on 16 × 32 tiles.
    Tiles,
    /// AVX-512 BF16: `vdpbf16ps` on 512-bit vectors.
    Vectors,
}

impl Unit {
    pub fn name(self) -> &'static str {
        match self {
            Unit::Tiles => "AMX tiles",
            Unit::Vectors => "AVX-512 BF16 vectors",
        }
    }

    /// Whether this process can run products on this unit.
    fn present(self) -> bool {
        match self {
            Unit::Tiles => tiles_available(),
            Unit::Vectors => vector_dot_products(),
        }
    }
}

/// The unit this process runs bf16 products on, if any: the tiles where it may use them, else the
/// vectors where the CPU has them (checked once, then cached).
pub fn unit() -> Option<Unit> {
    static UNIT: OnceLock<Option<Unit>> = OnceLock::new();
    *UNIT.get_or_init(|| {
        if detect() {
            Some(Unit::Tiles)
        } else if vector_dot_products() {
            Some(Unit::Vectors)
        } else {
            None
        }
    })
}

/// Whether this process can run bf16 products on either unit.
pub fn available() -> bool {
    unit().is_some()
}

/// Whether this process can use the AMX tiles (the faster unit, and `Precision::fastest`'s test).
pub fn tiles_available() -> bool {
    unit() == Some(Unit::Tiles)
}

/// Every unit this process can run bf16 products on, the preferred first (both on an Intel CPU
/// with AMX, whose tiles are the faster; [`gemm_bf16_on`] takes either, for tests and benchmarks).
pub fn units() -> Vec<Unit> {
    [Unit::Tiles, Unit::Vectors].into_iter().filter(|u| u.present()).collect()
}

/// Whether the CPU has the vector kernel's instructions: AVX-512 F, BW and BF16.
fn vector_dot_products() -> bool {
    vector_rounding() && {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx512f")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> bool {
    use std::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    // SAFETY: CPUID exists on every x86-64 CPU; XGETBV is only executed when CPUID says OSXSAVE.
    unsafe {
        if __cpuid(0).eax < 7 {
            return false;
        }
        let leaf7 = __cpuid_count(7, 0);
        let (amx_bf16, amx_tile) = (leaf7.edx >> 22 & 1 == 1, leaf7.edx >> 24 & 1 == 1);
        let osxsave = __cpuid(1).ecx >> 27 & 1 == 1;
        if !(amx_bf16 && amx_tile && osxsave) {
            return false;
        }
        // XCR0 bits 17 (TILECFG) and 18 (TILEDATA): the OS saves tile state across switches.
        if _xgetbv(0) >> 17 & 3 != 3 {
            return false;
        }
    }
    request_tile_permission()
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> bool {
    false
}

/// Linux grants the tile data state only to a process that asks: `arch_prctl(ARCH_REQ_XCOMP_PERM,
/// XFEATURE_XTILEDATA)`. Returns whether it was granted.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn request_tile_permission() -> bool {
    const SYS_ARCH_PRCTL: i64 = 158;
    const ARCH_REQ_XCOMP_PERM: i64 = 0x1023;
    const XFEATURE_XTILEDATA: i64 = 18;
    let ret: i64;
    // SAFETY: the arch_prctl system call with these arguments only changes this process's permitted
    // XSAVE features; it reads and writes no memory. rcx and r11 are clobbered by `syscall`.
    unsafe {
        std::arch::asm!(
            "syscall",
            inlateout("rax") SYS_ARCH_PRCTL => ret,
            in("rdi") ARCH_REQ_XCOMP_PERM,
            in("rsi") XFEATURE_XTILEDATA,
            lateout("rcx") _,
            lateout("r11") _,
            options(nostack),
        );
    }
    ret == 0
}

#[cfg(all(target_arch = "x86_64", not(target_os = "linux")))]
fn request_tile_permission() -> bool {
    false
}

/// Marks the upper halves of the vector registers unused (`vzeroupper`), where the CPU has AVX.
///
/// faer's AVX-512 f32 kernels return without doing so, and until something does, every SSE
/// instruction on that thread (most of this crate's element-wise code and libm's callers are
/// compiled for baseline x86-64) pays a state-transition penalty: an `exp` loop measured 3.6 ns per
/// call before a faer product and 128 ns after one on this project's machine (docs/method.md
/// "Arithmetic"). Compiled code clears the state itself at the end of its AVX functions; this is for
/// the hand-written kernels that do not.
pub fn clear_upper_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked above). vzeroupper zeroes bits 128 and up of the vector
        // registers, which no Rust code holds live across this call (they are caller-saved).
        unsafe { std::arch::x86_64::_mm256_zeroupper() };
    }
}

/// `x` rounded to bf16 as the CPU's `vcvtne2ps2bf16` rounds it, which packs most operands: round to
/// nearest even, a subnormal flushed to a zero of its sign, a NaN kept a quiet NaN. Runs the vector
/// unit does not cover (column tails) go through this, so every operand is rounded one way.
pub fn to_bf16(x: f32) -> u16 {
    let bits = x.to_bits();
    if x.is_nan() {
        return ((bits >> 16) | 0x40) as u16;
    }
    if x.is_subnormal() {
        return ((bits >> 16) & 0x8000) as u16;
    }
    ((bits + 0x7fff + ((bits >> 16) & 1)) >> 16) as u16
}

/// Whether the vector unit can round 32 floats at a time (AVX-512 BF16, and BW for the interleave;
/// std caches the detection).
fn vector_rounding() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512bf16") && std::arch::is_x86_feature_detected!("avx512bw")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `out[i] = to_bf16(src[i])`, and 0 for the rest of `out` (a packed row's padding), 32 at a time
/// on the vector unit where it can.
fn round_run(src: &[f32], out: &mut [u16]) {
    assert!(out.len() >= src.len(), "round_run: {} values into {}", src.len(), out.len());
    #[cfg(target_arch = "x86_64")]
    if vector_rounding() {
        // SAFETY: the CPU has AVX-512 BF16 and BW (checked above); `out` is long enough (asserted).
        return unsafe { round_run_avx512(src, out) };
    }
    let (values, padding) = out.split_at_mut(src.len());
    values.iter_mut().zip(src).for_each(|(o, &x)| *o = to_bf16(x));
    padding.fill(0);
}

/// [`round_run`] on the vector unit: whole chunks of 32, the last one under masks (a masked-off
/// lane is neither read nor written), so there is no scalar tail and no separate fill.
///
/// # Safety
/// The CPU must have AVX-512 F, BW and BF16; `out` at least as long as `src`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn round_run_avx512(src: &[f32], out: &mut [u16]) {
    use std::arch::x86_64::{__m512i, _mm512_cvtne2ps_pbh, _mm512_mask_storeu_epi16, _mm512_maskz_loadu_ps};
    let bits16 = |n: usize| if n >= 16 { 0xffff } else { (1u16 << n) - 1 };
    let bits32 = |n: usize| if n >= 32 { u32::MAX } else { (1u32 << n) - 1 };
    for start in (0..out.len()).step_by(32) {
        let valid = src.len().saturating_sub(start);
        // SAFETY: the masks read only floats start.. < src.len() and write only values start.. <
        // out.len(); an address past either slice is formed with wrapping_add and never accessed.
        unsafe {
            let at = src.as_ptr().wrapping_add(start);
            let lo = _mm512_maskz_loadu_ps(bits16(valid.min(16)), at);
            let hi = _mm512_maskz_loadu_ps(bits16(valid.saturating_sub(16)), at.wrapping_add(16));
            let packed: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
            _mm512_mask_storeu_epi16(out.as_mut_ptr().add(start).cast(), bits32(out.len() - start), packed);
        }
    }
}

/// `out[2i] = to_bf16(first[i])`, `out[2i + 1] = to_bf16(second[i])` (0 without a second): two
/// columns into the pair-interleaved layout, 16 pairs at a time on the vector unit where it can.
fn round_pairs(first: &[f32], second: Option<&[f32]>, out: &mut [u16]) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if vector_rounding() {
        // SAFETY: the CPU has AVX-512 BF16 and BW (checked above).
        done = unsafe { round_pairs_avx512(first, second, out) };
    }
    for (i, &x) in first.iter().enumerate().skip(done) {
        out[2 * i] = to_bf16(x);
        out[2 * i + 1] = second.map_or(0, |s| to_bf16(s[i]));
    }
}

/// The whole chunks of 16 of [`round_pairs`]; returns how many pairs it wrote.
///
/// # Safety
/// The CPU must have AVX-512 F, BW and BF16; `second` (if any) as long as `first`, `out` at least
/// twice as long.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn round_pairs_avx512(first: &[f32], second: Option<&[f32]>, out: &mut [u16]) -> usize {
    use std::arch::x86_64::{
        __m512i, _mm512_cvtne2ps_pbh, _mm512_loadu_ps, _mm512_loadu_si512, _mm512_permutexvar_epi16, _mm512_setzero_ps,
        _mm512_storeu_si512,
    };
    let chunks = first.len() / 16;
    assert!(out.len() >= chunks * 32 && second.is_none_or(|s| s.len() >= chunks * 16));
    // Rounded as (low half = first, high half = second), lane 2i takes value i of the low half and
    // lane 2i + 1 value i of the high half.
    let index: [u16; 32] = std::array::from_fn(|l| (l / 2 + 16 * (l % 2)) as u16);
    for c in 0..chunks {
        // SAFETY: 16 floats from 16 · c of `first` and `second`, and 32 u16 from 32 · c of `out`, lie
        // inside them.
        unsafe {
            let lo = _mm512_loadu_ps(first.as_ptr().add(16 * c));
            let hi = second.map_or(_mm512_setzero_ps(), |s| _mm512_loadu_ps(s.as_ptr().add(16 * c)));
            let rounded: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
            let pairs = _mm512_permutexvar_epi16(_mm512_loadu_si512(index.as_ptr().cast()), rounded);
            _mm512_storeu_si512(out.as_mut_ptr().add(32 * c).cast(), pairs);
        }
    }
    chunks * 16
}

/// The f32 a bf16 stands for.
pub fn from_bf16(h: u16) -> f32 {
    f32::from_bits(u32::from(h) << 16)
}

/// A 64-byte-aligned line of 32 bf16 values: the unit packed operands are allocated in.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([u16; 32]);

/// A 64-byte-aligned buffer of bf16 values (a multiple of 32). The packers write every value of it,
/// padding included, so a buffer can be reused from one product to the next without zeroing it:
/// allocating and zeroing fresh buffers (page faults, memset) had cost as much as the rounding.
struct Packed {
    lines: Vec<Line>,
}

thread_local! {
    /// The last product's buffers on this thread (its two operands, and the one-row product's
    /// columns before they are transposed), for the next product to reuse. Taken out while
    /// in use, so a product started on this thread meanwhile (rayon runs stolen work while a thread
    /// waits) finds none and allocates its own.
    static SPARE: std::cell::Cell<(Vec<Line>, Vec<Line>, Vec<Line>)> =
        const { std::cell::Cell::new((Vec::new(), Vec::new(), Vec::new())) };
}

impl Packed {
    /// `len` values in `lines`'s allocation (grown if needed); contents unspecified.
    fn reuse(mut lines: Vec<Line>, len: usize) -> Self {
        debug_assert_eq!(len % 32, 0);
        lines.resize(len / 32, Line([0; 32]));
        Self { lines }
    }
    fn as_mut_slice(&mut self) -> &mut [u16] {
        let len = self.lines.len() * 32;
        // SAFETY: `Line` is `repr(C)` around `[u16; 32]` with no padding (64 bytes, align 64), so the
        // lines are `len` contiguous, initialised u16 values.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast::<u16>(), len) }
    }
    /// The same values as pairs: element `i` is values `2i` (low half) and `2i + 1` (high half).
    fn as_mut_pairs(&mut self) -> &mut [u32] {
        let len = self.lines.len() * 16;
        // SAFETY: as above, and each 64-byte line is 16 initialised u32 (align 64 ≥ 4); x86-64 and
        // every target with tiles is little endian, so the low half is the first u16.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast::<u32>(), len) }
    }
    fn as_ptr(&self) -> *const u16 {
        self.lines.as_ptr().cast::<u16>()
    }
}

fn round_up(n: usize, to: usize) -> usize {
    n.div_ceil(to) * to
}

/// Two bf16 values as one pair, `lo` first.
fn pair(lo: u16, hi: u16) -> u32 {
    u32::from(lo) | u32::from(hi) << 16
}

/// Source rows a transposing packer gathers before writing: 16 pairs are one 64-byte line.
const GROUP: usize = 16;

/// `dst[r · stride + base + t] = group[t · len + r]` for the first `count` (≤ 16) rows of `group`:
/// each r writes `count` neighbouring pairs, a whole line when `count` is 16, where transposing one
/// source row at a time touches a line per value (those stores had cost more than the rounding; a
/// row at a time within the group, its lines in L1, measured 15 % slower than this).
fn transpose_group(group: &[u32], count: usize, len: usize, dst: &mut [u32], stride: usize, base: usize) {
    for r in 0..len {
        let line = &mut dst[r * stride + base..r * stride + base + count];
        line.iter_mut().enumerate().for_each(|(t, d)| *d = group[t * len + r]);
    }
}

/// Bᵀ packed: row n (of `n_pad`) holds column n of `b` (`k × n`), K padded to `k_pad` with zeros.
fn pack_transposed(b: MatRef<'_, f32>, n_pad: usize, k_pad: usize, lines: Vec<Line>) -> Packed {
    let (k, n) = (b.nrows(), b.ncols());
    let mut out = Packed::reuse(lines, n_pad * k_pad);
    if n > 1 && k > 0 && b.col_stride() == 1 {
        // Rows contiguous (a backward pass's Wᵀ): round rows of b on the vector unit, pair rows 2p
        // and 2p + 1 (K neighbours in Bᵀ), and transpose 16 pairs at a time into whole lines of Bᵀ.
        let row = |i: usize| b.row(i).transpose().try_as_col_major().map(|c| c.as_slice()).expect("unit stride");
        let (mut lo, mut hi) = (vec![0u16; n], vec![0u16; n]);
        let mut group = vec![0u32; GROUP * n];
        for p0 in (0..k.div_ceil(2)).step_by(GROUP) {
            let count = GROUP.min(k.div_ceil(2) - p0);
            for (t, pairs) in group.chunks_exact_mut(n).take(count).enumerate() {
                let r = 2 * (p0 + t);
                round_run(row(r), &mut lo);
                if r + 1 < k {
                    round_run(row(r + 1), &mut hi);
                } else {
                    hi.fill(0);
                }
                pairs.iter_mut().zip(lo.iter().zip(&hi)).for_each(|(p, (&l, &h))| *p = pair(l, h));
            }
            transpose_group(&group, count, n, out.as_mut_pairs(), k_pad / 2, p0);
        }
        let o = out.as_mut_slice();
        for j in 0..n {
            o[j * k_pad + k..(j + 1) * k_pad].fill(0);
        }
    } else {
        // Columns of b as rows, each with its padding.
        let o = out.as_mut_slice();
        for j in 0..n {
            let row = &mut o[j * k_pad..(j + 1) * k_pad];
            let col = b.col(j);
            match col.try_as_col_major() {
                Some(c) => round_run(c.as_slice(), row),
                None => {
                    row[..k].iter_mut().zip(col.iter()).for_each(|(r, &x)| *r = to_bf16(x));
                    row[k..].fill(0);
                }
            }
        }
    }
    out.as_mut_slice()[n * k_pad..].fill(0);
    out
}

/// Aᵀ packed pair-interleaved: row r holds `(a[m, 2r], a[m, 2r + 1])` for m in `0..m_pad`, zeros
/// past `a`'s rows and columns.
fn pack_interleaved(a: MatRef<'_, f32>, m_pad: usize, k_pad: usize, lines: Vec<Line>) -> Packed {
    let (m, k) = (a.nrows(), a.ncols());
    let pairs = k.div_ceil(2);
    let mut out = Packed::reuse(lines, k_pad / 2 * 2 * m_pad);
    if k > 1 && a.col_stride() == 1 {
        // Rows contiguous (a backward pass's xᵀ): round each row at once, and transpose 16 rows'
        // pairs at a time into whole lines of Aᵀ.
        let mut rounded = vec![0u16; 2 * pairs];
        let mut group = vec![0u32; GROUP * pairs];
        for i0 in (0..m).step_by(GROUP) {
            let count = GROUP.min(m - i0);
            for (t, row_pairs) in group.chunks_exact_mut(pairs).take(count).enumerate() {
                let row = a.row(i0 + t).transpose();
                round_run(row.try_as_col_major().expect("unit stride").as_slice(), &mut rounded[..k]);
                row_pairs.iter_mut().zip(rounded.chunks_exact(2)).for_each(|(q, v)| *q = pair(v[0], v[1]));
            }
            transpose_group(&group, count, pairs, out.as_mut_pairs(), m_pad, i0);
        }
    } else {
        let o = out.as_mut_slice();
        for r in 0..pairs {
            let row = &mut o[r * 2 * m_pad..r * 2 * m_pad + 2 * m];
            let (c0, c1) = (a.col(2 * r), (2 * r + 1 < k).then(|| a.col(2 * r + 1)));
            match (c0.try_as_col_major(), c1.map(|c| c.try_as_col_major())) {
                (Some(v0), None) => round_pairs(v0.as_slice(), None, row),
                (Some(v0), Some(Some(v1))) => round_pairs(v0.as_slice(), Some(v1.as_slice()), row),
                _ => {
                    // A strided column (not this crate's own matrices): one value at a time.
                    for (i, p) in row.chunks_exact_mut(2).enumerate() {
                        p[0] = to_bf16(c0[i]);
                        p[1] = c1.map_or(0, |c| to_bf16(c[i]));
                    }
                }
            }
        }
    }
    let o = out.as_mut_pairs();
    for r in 0..pairs {
        o[r * m_pad + m..(r + 1) * m_pad].fill(0);
    }
    o[pairs * m_pad..].fill(0);
    out
}

/// `rows` (`n_pad` rows of `pairs` bf16 pairs) transposed into `lines`: row r of the result holds
/// pair r of every row, side by side (the layout [`pack_interleaved`] writes), by 16 × 16 blocks in
/// registers.
///
/// # Safety
/// The CPU has AVX-512 F; `n_pad` and `pairs` are multiples of 16 and `rows` holds `n_pad · pairs` pairs.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn interleave_rows(rows: &Packed, n_pad: usize, pairs: usize, lines: Vec<Line>) -> Packed {
    use std::arch::x86_64::{
        __m512i, _mm512_load_si512, _mm512_shuffle_i32x4, _mm512_store_si512, _mm512_unpackhi_epi32,
        _mm512_unpackhi_epi64, _mm512_unpacklo_epi32, _mm512_unpacklo_epi64,
    };
    debug_assert!(n_pad.is_multiple_of(16) && pairs.is_multiple_of(16) && rows.lines.len() * 16 == n_pad * pairs);
    let mut out = Packed::reuse(lines, n_pad * pairs * 2);
    let from = rows.as_ptr().cast::<u32>();
    let to = out.as_mut_pairs().as_mut_ptr();
    for j0 in (0..n_pad).step_by(16) {
        for r0 in (0..pairs).step_by(16) {
            // SAFETY: rows j0..j0 + 16 (< n_pad) at pairs r0..r0 + 16 (< pairs) lie inside `rows`, and
            // rows r0..r0 + 16 at pairs j0..j0 + 16 inside `out`; every address is a multiple of 16
            // pairs from a 64-byte-aligned buffer.
            unsafe {
                let r: [__m512i; 16] =
                    std::array::from_fn(|i| _mm512_load_si512(from.add((j0 + i) * pairs + r0).cast()));
                // Pairs of rows interleaved by one pair, then by two, within each 128-bit lane: lane L
                // of u[4i + c] holds pair 4L + c of rows 4i..4i + 4.
                let t: [__m512i; 16] = std::array::from_fn(|i| {
                    let (a, b) = (r[i & !1], r[i | 1]);
                    if i % 2 == 0 { _mm512_unpacklo_epi32(a, b) } else { _mm512_unpackhi_epi32(a, b) }
                });
                let u: [__m512i; 16] = std::array::from_fn(|i| {
                    let (g, c) = (i / 4 * 4, i % 4);
                    let (a, b) = (t[g + c / 2], t[g + 2 + c / 2]);
                    if c % 2 == 0 { _mm512_unpacklo_epi64(a, b) } else { _mm512_unpackhi_epi64(a, b) }
                });
                // Then the 4 × 4 lanes of u[c], u[4 + c], u[8 + c], u[12 + c]: pair 4L + c of all 16 rows.
                for c in 0..4 {
                    let (a, b, cc, d) = (u[c], u[4 + c], u[8 + c], u[12 + c]);
                    let v0 = _mm512_shuffle_i32x4::<0x44>(a, b);
                    let v1 = _mm512_shuffle_i32x4::<0xee>(a, b);
                    let v2 = _mm512_shuffle_i32x4::<0x44>(cc, d);
                    let v3 = _mm512_shuffle_i32x4::<0xee>(cc, d);
                    let lanes = [
                        _mm512_shuffle_i32x4::<0x88>(v0, v2),
                        _mm512_shuffle_i32x4::<0xdd>(v0, v2),
                        _mm512_shuffle_i32x4::<0x88>(v1, v3),
                        _mm512_shuffle_i32x4::<0xdd>(v1, v3),
                    ];
                    for (l, pair) in lanes.into_iter().enumerate() {
                        _mm512_store_si512(to.add((r0 + 4 * l + c) * n_pad + j0).cast(), pair);
                    }
                }
            }
        }
    }
    out
}

/// `dst = lhs · rhs`, or `dst += lhs · rhs` when `accumulate`, in bf16 on this CPU's [`unit`], with
/// `threads` threads of the current rayon pool. Returns false (and leaves `dst` alone) where no unit
/// is [`available`] or `dst` is not a contiguous column-major matrix; the caller then takes faer's
/// path.
pub fn gemm_bf16(
    dst: MatMut<'_, f32>,
    accumulate: bool,
    lhs: MatRef<'_, f32>,
    rhs: MatRef<'_, f32>,
    threads: usize,
) -> bool {
    unit().is_some_and(|unit| gemm_bf16_on(unit, dst, accumulate, lhs, rhs, threads))
}

/// [`gemm_bf16`] on a chosen unit, which the CPU must have (a test and a benchmark compare the two
/// where both exist). Returns false where `unit` is not this CPU's or `dst` is not contiguous.
pub fn gemm_bf16_on(
    unit: Unit,
    dst: MatMut<'_, f32>,
    accumulate: bool,
    lhs: MatRef<'_, f32>,
    rhs: MatRef<'_, f32>,
    threads: usize,
) -> bool {
    let (m, n, k) = (dst.nrows(), dst.ncols(), lhs.ncols());
    assert!(lhs.nrows() == m && rhs.nrows() == k && rhs.ncols() == n, "gemm_bf16: shapes do not agree");
    if !unit.present() || (m > 1 && dst.row_stride() != 1) || (n > 1 && dst.col_stride() != m as isize) {
        return false;
    }
    if m == 0 || n == 0 {
        return true;
    }
    pack_and_multiply(unit, dst, accumulate, lhs, rhs, threads);
    true
}

/// Elsewhere than x86-64 there is no unit ([`available`] is false), so this is never reached.
#[cfg(not(target_arch = "x86_64"))]
fn pack_and_multiply(_: Unit, _: MatMut<'_, f32>, _: bool, _: MatRef<'_, f32>, _: MatRef<'_, f32>, _: usize) {
    unreachable!("no bf16 unit off x86-64")
}

/// [`gemm_bf16_on`] past its checks (the unit present, `dst` contiguous and not empty): packs both
/// operands and multiplies.
#[cfg(target_arch = "x86_64")]
fn pack_and_multiply(
    unit: Unit,
    dst: MatMut<'_, f32>,
    accumulate: bool,
    lhs: MatRef<'_, f32>,
    rhs: MatRef<'_, f32>,
    threads: usize,
) {
    let (m, n, k) = (dst.nrows(), dst.ncols(), lhs.ncols());
    // SAFETY: rows are contiguous (row stride 1) and columns follow each other (stride m), so the
    // matrix is the m · n floats from its first element, borrowed mutably through `dst`.
    let dst = unsafe { std::slice::from_raw_parts_mut(dst.as_ptr_mut(), m * n) };
    let k_pad = round_up(k.max(1), BLOCK);
    let (spare_bt, spare_av, mut spare_rows) = SPARE.take();
    let (bt, av) = if unit == Unit::Vectors && m == 1 && n > 1 {
        // One row (a policy acting on one observation): the vector kernel's lanes run over rows, so
        // 31 of its 32 would be padding. The product is taken transposed instead, dstᵀ = rhsᵀ · lhsᵀ
        // (one row is one column: the same n floats), with the outputs in the lanes. Each output
        // still adds the same pair products in the same order, and `vdpbf16ps` gives the same sum
        // whichever operand holds a pair, so the bits are those of the row-major product.
        let n_pad = round_up(n, BLOCK);
        // rhs's columns as rows (the usual Bᵀ, cheap where each column is contiguous, as a layer's
        // weight is), then transposed pair by pair with the outputs side by side: rhsᵀ interleaved.
        let rows = pack_transposed(rhs, n_pad, k_pad, spare_rows);
        let bt = pack_transposed(lhs.transpose(), BLOCK, k_pad, spare_bt);
        // SAFETY: the unit is the vectors, so the CPU has AVX-512 F (`gemm_bf16_on` checked it).
        let av = unsafe { interleave_rows(&rows, n_pad, k_pad / 2, spare_av) };
        multiply(&Kernel { unit, bt: &bt, av: &av, m: n, m_pad: n_pad, k_pad, accumulate }, dst, 1, threads);
        spare_rows = rows.lines;
        (bt, av)
    } else {
        let (m_pad, n_pad) = (round_up(m, BLOCK), round_up(n, BLOCK));
        let bt = pack_transposed(rhs, n_pad, k_pad, spare_bt);
        let av = pack_interleaved(lhs, m_pad, k_pad, spare_av);
        multiply(&Kernel { unit, bt: &bt, av: &av, m, m_pad, k_pad, accumulate }, dst, n, threads);
        (bt, av)
    };
    SPARE.set((bt.lines, av.lines, spare_rows));
}

/// The packed product into `dst` (`n` columns), on `threads` threads.
#[cfg(target_arch = "x86_64")]
fn multiply(kernel: &Kernel<'_>, dst: &mut [f32], n: usize, threads: usize) {
    let (m, blocks) = (kernel.m, n.div_ceil(BLOCK));
    let threads = threads.clamp(1, blocks);
    if threads == 1 {
        kernel.columns(dst, 0, n);
        return;
    }
    // Whole blocks of columns per thread, in order: which thread computes a column does not change it.
    let per = blocks.div_ceil(threads) * BLOCK;
    rayon::scope(|s| {
        let mut rest = dst;
        let mut start = 0;
        while start < n {
            let cols = per.min(n - start);
            let (mine, others) = rest.split_at_mut(cols * m);
            rest = others;
            s.spawn(move |_| kernel.columns(mine, start, cols));
            start += cols;
        }
    });
}

/// One product's packed operands and shape.
#[cfg(target_arch = "x86_64")]
struct Kernel<'a> {
    unit: Unit,
    bt: &'a Packed,
    av: &'a Packed,
    m: usize,
    m_pad: usize,
    k_pad: usize,
    accumulate: bool,
}

/// The tile configuration: palette 1, tiles 0–7 each 16 rows × 64 bytes.
#[cfg(target_arch = "x86_64")]
#[repr(C, align(64))]
struct TileConfig([u8; 64]);

#[cfg(target_arch = "x86_64")]
impl TileConfig {
    fn sixteen_by_sixty_four() -> Self {
        let mut c = [0u8; 64];
        c[0] = 1;
        for t in 0..8 {
            c[16 + 2 * t] = 64; // bytes per row (u16, little endian)
            c[48 + t] = 16; // rows
        }
        Self(c)
    }
}

#[cfg(target_arch = "x86_64")]
impl Kernel<'_> {
    /// Columns `first..first + cols` of the product into `dst` (those columns, `m` floats each);
    /// `first` is a multiple of [`BLOCK`] ([`multiply`] splits whole blocks).
    fn columns(&self, dst: &mut [f32], first: usize, cols: usize) {
        match self.unit {
            Unit::Tiles => self.tile_columns(dst, first, cols),
            // SAFETY: the unit was checked by `gemm_bf16_on`: the CPU has AVX-512 F, BW and BF16.
            Unit::Vectors => unsafe { self.vector_columns(dst, first, cols) },
        }
    }

    /// [`Self::columns`] on the vectors: blocks of 32 rows × [`VECTOR_COLS`] columns, each held in
    /// registers over all of K; a ragged last group of columns one column at a time (each column's
    /// sums are the same either way).
    ///
    /// # Safety
    /// The CPU has AVX-512 F, BW and BF16.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    unsafe fn vector_columns(&self, dst: &mut [f32], first: usize, cols: usize) {
        for n0 in (0..cols).step_by(VECTOR_COLS) {
            let nn = VECTOR_COLS.min(cols - n0);
            for m0 in (0..self.m).step_by(BLOCK) {
                // SAFETY: the CPU has the features (this function's contract); columns n0.. lie
                // inside `cols`, rows m0.. inside m.
                unsafe {
                    if nn == VECTOR_COLS {
                        self.vector_block::<VECTOR_COLS>(dst, first, n0, m0);
                    } else {
                        (n0..n0 + nn).for_each(|j| self.vector_block::<1>(dst, first, j, m0));
                    }
                }
            }
        }
    }

    /// The block of rows `m0..m0 + 32` (fewer at the end, under masks) and the `NN` columns from `n0`
    /// of this call's columns, in `2 · NN` zmm accumulators over all of K.
    ///
    /// # Safety
    /// The CPU has AVX-512 F, BW and BF16; `n0 + NN` ≤ the call's columns, `m0 < m`.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    #[inline]
    unsafe fn vector_block<const NN: usize>(&self, dst: &mut [f32], first: usize, n0: usize, m0: usize) {
        use std::arch::x86_64::{
            __m512, __m512bh, __m512i, _mm512_dpbf16_ps, _mm512_load_si512, _mm512_mask_storeu_ps,
            _mm512_maskz_loadu_ps, _mm512_set1_epi32, _mm512_setzero_ps,
        };
        let (m, pairs) = (self.m, self.k_pad / 2);
        let (av, bt) = (self.av.as_ptr().cast::<u32>(), self.bt.as_ptr().cast::<u32>());
        // A bit per row of the block: rows 0–15 in the first register, 16–31 in the second.
        let bits = |n: usize| if n >= 16 { 0xffff } else { (1u16 << n) - 1 };
        let rows = BLOCK.min(m - m0);
        let (lo, hi) = (bits(rows.min(16)), bits(rows.saturating_sub(16)));
        let mut acc = [[_mm512_setzero_ps(); 2]; NN];
        if self.accumulate {
            for (j, c) in acc.iter_mut().enumerate() {
                // SAFETY: column n0 + j of `dst` exists (the contract); the masks read only its rows m0.. < m.
                unsafe {
                    let at = dst.as_ptr().add((n0 + j) * m + m0);
                    // The second half's address may lie past `dst` when its mask is empty: wrapping_add.
                    *c = [_mm512_maskz_loadu_ps(lo, at), _mm512_maskz_loadu_ps(hi, at.wrapping_add(16))];
                }
            }
        }
        // Column n0 + j of this call is row first + n0 + j of Bᵀ, below n_pad (a multiple of 32 past
        // the columns).
        let b_row = |j: usize| (first + n0 + j) * pairs;
        for r in 0..pairs {
            // SAFETY: pairs m0..m0 + 32 of row r of Aᵀ lie inside its m_pad (a multiple of 32), 64-byte
            // aligned (the buffer is, and m0 + 16 is a multiple of 16 pairs); pair r of the B rows lies
            // inside their k_pad / 2.
            unsafe {
                let a: [__m512bh; 2] = std::mem::transmute([
                    _mm512_load_si512(av.add(r * self.m_pad + m0).cast::<__m512i>()),
                    _mm512_load_si512(av.add(r * self.m_pad + m0 + 16).cast::<__m512i>()),
                ]);
                for (j, c) in acc.iter_mut().enumerate() {
                    let b: __m512bh = std::mem::transmute(_mm512_set1_epi32(*bt.add(b_row(j) + r) as i32));
                    c[0] = _mm512_dpbf16_ps(c[0], a[0], b);
                    c[1] = _mm512_dpbf16_ps(c[1], a[1], b);
                }
            }
        }
        for (j, c) in acc.iter().enumerate() {
            // SAFETY: as for the loads above.
            unsafe {
                let at = dst.as_mut_ptr().add((n0 + j) * m + m0);
                let [c0, c1]: [__m512; 2] = *c;
                _mm512_mask_storeu_ps(at, lo, c0);
                _mm512_mask_storeu_ps(at.wrapping_add(16), hi, c1);
            }
        }
    }

    /// [`Self::columns`] on the tiles.
    fn tile_columns(&self, dst: &mut [f32], first: usize, cols: usize) {
        let m = self.m;
        let config = TileConfig::sixteen_by_sixty_four();
        let mut scratch = [0.0f32; BLOCK * BLOCK];
        // SAFETY: tiles are available (checked by the caller) and the configuration is 64 bytes.
        unsafe { std::arch::asm!("ldtilecfg [{0}]", in(reg) config.0.as_ptr(), options(nostack)) };
        for n0 in (0..cols).step_by(BLOCK) {
            for m0 in (0..m).step_by(BLOCK) {
                let whole = n0 + BLOCK <= cols && m0 + BLOCK <= m;
                if whole {
                    // SAFETY: the block's 32 columns × 32 rows lie inside `dst` (whole).
                    unsafe { self.block(dst.as_mut_ptr().add(n0 * m + m0), m, first + n0, m0) };
                } else {
                    let (nn, mm) = ((cols - n0).min(BLOCK), (m - m0).min(BLOCK));
                    for j in 0..nn {
                        let out = &mut scratch[j * BLOCK..(j + 1) * BLOCK];
                        if self.accumulate {
                            out[..mm].copy_from_slice(&dst[(n0 + j) * m + m0..(n0 + j) * m + m0 + mm]);
                        }
                    }
                    // SAFETY: the scratch block is 32 × 32 floats with row stride 32.
                    unsafe { self.block(scratch.as_mut_ptr(), BLOCK, first + n0, m0) };
                    for j in 0..nn {
                        dst[(n0 + j) * m + m0..(n0 + j) * m + m0 + mm]
                            .copy_from_slice(&scratch[j * BLOCK..j * BLOCK + mm]);
                    }
                }
            }
        }
        // SAFETY: releases this thread's tile configuration.
        unsafe { std::arch::asm!("tilerelease", options(nostack)) };
    }

    /// The 32 × 32 block of Cᵀ at (rows `n0`, columns `m0`) into `out` (row stride `stride` floats):
    /// four accumulator tiles over K, loaded from `out` first when accumulating.
    ///
    /// # Safety
    /// Tiles configured as [`TileConfig::sixteen_by_sixty_four`]; `out` valid for 32 rows of 32 floats
    /// at `stride`; `n0 + 32 <= n_pad`, `m0 + 32 <= m_pad`.
    unsafe fn block(&self, out: *mut f32, stride: usize, n0: usize, m0: usize) {
        let c_stride = stride * 4;
        let (c00, c01) = (out, unsafe { out.add(16) });
        let (c10, c11) = unsafe { (out.add(16 * stride), out.add(16 * stride + 16)) };
        unsafe {
            if self.accumulate {
                std::arch::asm!(
                    "tileloadd tmm0, [{c00} + {s}*1]",
                    "tileloadd tmm1, [{c01} + {s}*1]",
                    "tileloadd tmm2, [{c10} + {s}*1]",
                    "tileloadd tmm3, [{c11} + {s}*1]",
                    c00 = in(reg) c00, c01 = in(reg) c01, c10 = in(reg) c10, c11 = in(reg) c11, s = in(reg) c_stride,
                    options(nostack, readonly),
                );
            } else {
                std::arch::asm!(
                    "tilezero tmm0",
                    "tilezero tmm1",
                    "tilezero tmm2",
                    "tilezero tmm3",
                    options(nostack, nomem)
                );
            }
        }
        let a_stride = self.k_pad * 2;
        let b_stride = self.m_pad * 4;
        for kb in 0..self.k_pad / BLOCK {
            // SAFETY: rows n0..n0 + 32 of bt from column kb · 32 (64 bytes each), and rows
            // kb · 16..+16 of av from pair column m0 (64 bytes each for m0 and m0 + 16), inside the
            // padded buffers.
            unsafe {
                let a0 = self.bt.as_ptr().add(n0 * self.k_pad + kb * BLOCK);
                let a1 = a0.add(16 * self.k_pad);
                let b0 = self.av.as_ptr().add(kb * 16 * 2 * self.m_pad + 2 * m0);
                let b1 = b0.add(32);
                std::arch::asm!(
                    "tileloadd tmm4, [{a0} + {sa}*1]",
                    "tileloadd tmm5, [{a1} + {sa}*1]",
                    "tileloadd tmm6, [{b0} + {sb}*1]",
                    "tileloadd tmm7, [{b1} + {sb}*1]",
                    "tdpbf16ps tmm0, tmm4, tmm6",
                    "tdpbf16ps tmm1, tmm4, tmm7",
                    "tdpbf16ps tmm2, tmm5, tmm6",
                    "tdpbf16ps tmm3, tmm5, tmm7",
                    a0 = in(reg) a0, a1 = in(reg) a1, b0 = in(reg) b0, b1 = in(reg) b1,
                    sa = in(reg) a_stride, sb = in(reg) b_stride,
                    options(nostack, readonly),
                );
            }
        }
        // SAFETY: `out` holds 32 rows of 32 floats at `stride` (the caller's contract).
        unsafe {
            std::arch::asm!(
                "tilestored [{c00} + {s}*1], tmm0",
                "tilestored [{c01} + {s}*1], tmm1",
                "tilestored [{c10} + {s}*1], tmm2",
                "tilestored [{c11} + {s}*1], tmm3",
                c00 = in(reg) c00, c01 = in(reg) c01, c10 = in(reg) c10, c11 = in(reg) c11, s = in(reg) c_stride,
                options(nostack),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Matrix;
    use faer::Mat;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `m` as this crate's contiguous column-major matrix.
    fn contiguous(m: &Mat<f32>) -> Matrix {
        Matrix::from_col_major(
            m.nrows(),
            m.ncols(),
            (0..m.ncols()).flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)])).collect(),
        )
    }

    fn random(rows: usize, cols: usize, seed: u64) -> Mat<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Mat::from_fn(rows, cols, |_, _| rng.random::<f32>() * 2.0 - 1.0)
    }

    /// Σ_k bf16(a[i, k]) · bf16(b[k, j]) in f64, and Σ_k |a| |b| (the scale of its rounding).
    fn reference(a: MatRef<'_, f32>, b: MatRef<'_, f32>) -> (Mat<f64>, Mat<f64>) {
        let r = |x: f32| f64::from(from_bf16(to_bf16(x)));
        let exact =
            Mat::from_fn(a.nrows(), b.ncols(), |i, j| (0..a.ncols()).map(|k| r(a[(i, k)]) * r(b[(k, j)])).sum());
        let scale = Mat::from_fn(a.nrows(), b.ncols(), |i, j| {
            (0..a.ncols()).map(|k| (r(a[(i, k)]) * r(b[(k, j)])).abs()).sum()
        });
        (exact, scale)
    }

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3f80);
        // 1 + 2⁻⁸ is halfway between 1 and 1 + 2⁻⁷: to the even one, 1.
        assert_eq!(from_bf16(to_bf16(1.0 + 2f32.powi(-8))), 1.0);
        // 1 + 3 · 2⁻⁸ is halfway between 1 + 2⁻⁷ and 1 + 2⁻⁶: to the even one, 1 + 2⁻⁶.
        assert_eq!(from_bf16(to_bf16(1.0 + 3.0 * 2f32.powi(-8))), 1.0 + 2f32.powi(-6));
        assert_eq!(from_bf16(to_bf16(-3.0)), -3.0);
        assert!(from_bf16(to_bf16(f32::NAN)).is_nan());
        assert_eq!(from_bf16(to_bf16(f32::INFINITY)), f32::INFINITY);
        assert_eq!(to_bf16(-1e-40), 0x8000, "a subnormal is flushed, as the vector unit does");
    }

    #[test]
    fn the_vector_rounding_equals_the_scalar_one() {
        // Values around every rounding case: ties, subnormals, infinities, NaN, large and small.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut src: Vec<f32> = (0..997).map(|_| f32::from_bits(rng.random::<u32>())).collect();
        src.extend([1.0 + 2f32.powi(-8), 1.0 + 3.0 * 2f32.powi(-8), 1e-40, -1e-40, f32::INFINITY, f32::MAX, 0.0, -0.0]);
        let scalar: Vec<u16> = src.iter().map(|&x| to_bf16(x)).collect();
        let mut run = vec![0u16; src.len()];
        round_run(&src, &mut run);
        let same = |a: u16, b: u16| a == b || (from_bf16(a).is_nan() && from_bf16(b).is_nan());
        assert!(scalar.iter().zip(&run).all(|(&a, &b)| same(a, b)));
        // Into a longer row (a packed row with its padding, here dirty): the rest becomes zeros, at
        // every length around the 32-value chunks.
        for len in [0, 1, 15, 16, 17, 31, 32, 33, 66, 997] {
            let mut padded = vec![0xabcd_u16; round_up(len.max(1), 32) + 32];
            round_run(&src[..len], &mut padded);
            assert!(scalar[..len].iter().zip(&padded).all(|(&a, &b)| same(a, b)), "{len}");
            assert!(padded[len..].iter().all(|&v| v == 0), "{len}: padding not zeroed");
        }
        let reversed: Vec<f32> = src.iter().rev().copied().collect();
        let mut pairs = vec![0u16; 2 * src.len()];
        round_pairs(&src, Some(&reversed), &mut pairs);
        let n = src.len();
        assert!((0..n).all(|i| same(pairs[2 * i], scalar[i]) && same(pairs[2 * i + 1], scalar[n - 1 - i])));
        round_pairs(&src, None, &mut pairs);
        assert!((0..n).all(|i| same(pairs[2 * i], scalar[i]) && pairs[2 * i + 1] == 0));
    }

    #[test]
    fn the_bf16_product_equals_the_bf16_reference_at_every_shape_and_thread_count() {
        if !available() {
            // Without a unit the kernel refuses every product, leaving the destination as it was, so
            // the caller's f32 path computes it; and a bf16 run is refused where it is asked for.
            let mut c = contiguous(&random(5, 3, 3));
            let before = c.clone();
            assert!(!gemm_bf16(c.view_mut(), false, random(5, 4, 1).as_ref(), random(4, 3, 2).as_ref(), 1));
            assert_eq!(c, before);
            let err = crate::nn::Precision::Bf16.check_available().unwrap_err();
            assert!(err.to_string().contains("AMX") && err.to_string().contains("AVX-512 BF16"), "{err}");
            return;
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        for unit in units() {
            // Whole blocks, ragged edges on every side (16 rows and fewer, columns past a multiple of
            // the vector kernel's 8), K of 1, and the SAC layer's 256 × 322 × 256.
            for (m, k, n) in [(32, 32, 32), (37, 45, 70), (1, 1, 1), (5, 300, 3), (17, 64, 9), (256, 322, 256)] {
                let (a, b) = (random(m, k, 1), random(k, n, 2));
                let (exact, scale) = reference(a.as_ref(), b.as_ref());
                for accumulate in [false, true] {
                    let start = contiguous(&random(m, n, 3));
                    let mut one = start.clone();
                    assert!(gemm_bf16_on(unit, one.view_mut(), accumulate, a.as_ref(), b.as_ref(), 1));
                    let mut two = start.clone();
                    pool.install(|| assert!(gemm_bf16_on(unit, two.view_mut(), accumulate, a.as_ref(), b.as_ref(), 2)));
                    for j in 0..n {
                        for i in 0..m {
                            let want = exact[(i, j)] + if accumulate { f64::from(start.get(i, j)) } else { 0.0 };
                            let err = (f64::from(one.get(i, j)) - want).abs();
                            let what = format!("{} {m}×{k}×{n} ({i}, {j})", unit.name());
                            assert!(err <= 1e-6 * (scale[(i, j)] + 1.0), "{what}: {} vs {want}", one.get(i, j));
                            assert_eq!(
                                one.get(i, j).to_bits(),
                                two.get(i, j).to_bits(),
                                "{what}: 1 and 2 threads differ"
                            );
                        }
                    }
                }
            }
        }
    }

    /// A one-row product (a policy acting on one observation) runs transposed on the vectors; its
    /// bits are those of the same row inside a larger product, with and without accumulating, at
    /// the acting layers' shapes, K odd and outputs past a multiple of 16 and 32.
    #[test]
    fn a_one_row_product_has_the_bits_of_that_row_in_a_larger_one() {
        for unit in units() {
            for (k, n) in [(66, 128), (194, 128), (273, 256), (128, 12), (7, 3), (33, 70), (1, 40)] {
                let (x, b) = (random(3, k, 1), random(k, n, 2));
                let start = contiguous(&random(3, n, 3));
                for accumulate in [false, true] {
                    let mut three = start.clone();
                    assert!(gemm_bf16_on(unit, three.view_mut(), accumulate, x.as_ref(), b.as_ref(), 1));
                    // The row as its own contiguous matrix (what acting passes) and as a view into x.
                    let row = contiguous(&Mat::from_fn(1, k, |_, c| x[(0, c)]));
                    for (lhs, what) in [(row.view(), "contiguous"), (x.as_ref().subrows(0, 1), "a view")] {
                        let mut one = contiguous(&Mat::from_fn(1, n, |_, j| start.get(0, j)));
                        assert!(gemm_bf16_on(unit, one.view_mut(), accumulate, lhs, b.as_ref(), 1));
                        for j in 0..n {
                            assert_eq!(
                                one.get(0, j).to_bits(),
                                three.get(0, j).to_bits(),
                                "{} 1×{k}×{n} ({what}) accumulate {accumulate}: column {j}",
                                unit.name()
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_product_writes_nothing_outside_its_destination() {
        // A destination inside a larger buffer (the ragged last block of rows and columns written
        // under masks or through scratch): the floats around it keep their values.
        for unit in units() {
            for (m, k, n) in [(5, 7, 3), (17, 33, 9), (40, 20, 13)] {
                let (a, b) = (random(m, k, 1), random(k, n, 2));
                let mut buffer = vec![7.5f32; m * n + 64];
                let dst = faer::MatMut::from_column_major_slice_mut(&mut buffer[32..32 + m * n], m, n);
                assert!(gemm_bf16_on(unit, dst, false, a.as_ref(), b.as_ref(), 1));
                let untouched = buffer[..32].iter().chain(&buffer[32 + m * n..]).all(|&v| v == 7.5);
                assert!(untouched, "{} {m}×{k}×{n}: a float outside the destination changed", unit.name());
            }
        }
    }

    #[test]
    fn transposed_and_strided_operands_are_read_as_the_views_say() {
        if !available() {
            // Refused whatever the views (the f32 path reads them; its own tests cover it).
            let (at, wide) = (random(41, 33, 4), random(41, 50, 5));
            let mut c = Matrix::zeros(33, 20);
            assert!(!gemm_bf16(c.view_mut(), false, at.as_ref().transpose(), wide.as_ref().subcols(7, 20), 1));
            assert!(c.data().iter().all(|&v| v == 0.0));
            return;
        }
        // The bf16 product of `a` and `b` on every unit (from the packers' buffers as the last
        // product left them) against the bf16 reference.
        let check = |a: MatRef<'_, f32>, b: MatRef<'_, f32>, what: &str| {
            let (exact, scale) = reference(a, b);
            for unit in units() {
                let mut c = Matrix::zeros(a.nrows(), b.ncols());
                assert!(gemm_bf16_on(unit, c.view_mut(), false, a, b, 1));
                for j in 0..b.ncols() {
                    for i in 0..a.nrows() {
                        let err = (f64::from(c.get(i, j)) - exact[(i, j)]).abs();
                        let got = c.get(i, j);
                        assert!(
                            err <= 1e-6 * (scale[(i, j)] + 1.0),
                            "{} {what} ({i}, {j}): {got} vs {}",
                            unit.name(),
                            exact[(i, j)]
                        );
                    }
                }
            }
        };
        // lhs as the transpose of a stored 41 × 33 matrix (a backward pass's xᵀ, K odd), rhs a column range.
        let (at, wide) = (random(41, 33, 4), random(41, 50, 5));
        let (a, b) = (at.as_ref().transpose(), wide.as_ref().subcols(7, 20));
        check(a, b, "lhs transposed");
        // rhs as the transpose of a stored matrix (a backward pass's Wᵀ: rows contiguous), K odd, on
        // buffers a larger product left full of other values, which must not leak into the padding.
        let mut dirty = Matrix::zeros(64, 64);
        assert!(gemm_bf16(dirty.view_mut(), false, random(64, 80, 8).as_ref(), random(80, 64, 9).as_ref(), 1));
        let (bt, lhs) = (random(19, 13, 6), random(21, 13, 7));
        check(lhs.as_ref(), bt.as_ref().transpose(), "rhs transposed");
        // Columns with a stride other than 1 (rows reversed): read one value at a time, K odd.
        let (wide_a, wide_b) = (random(9, 7, 10), random(7, 11, 11));
        check(wide_a.as_ref().reverse_rows(), wide_b.as_ref().reverse_rows(), "strided columns");
        // A destination that is not contiguous is left to the f32 path.
        let mut big = Matrix::zeros(41, 20);
        assert!(!gemm_bf16(big.view_mut().subrows_mut(0, 33), false, a, b, 1));
    }
}
