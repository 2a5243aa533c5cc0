//! `host::CacheLineAligned` installed as this test binary's global allocator (as the
//! `cardiomech` program installs it): large blocks start on 64-byte boundaries, small
//! ones keep the alignment they ask for, and growing, shrinking and zeroed blocks keep
//! their contents across the threshold in both directions.

use std::alloc::Layout;

use cardiomech::host::CacheLineAligned;

#[global_allocator]
static ALLOCATOR: CacheLineAligned = CacheLineAligned;

fn offset<T>(v: &[T]) -> usize {
    v.as_ptr() as usize % CacheLineAligned::ALIGN
}

#[test]
fn the_layout_is_raised_only_for_large_blocks() {
    let small = Layout::from_size_align(CacheLineAligned::FROM_BYTES - 8, 8).unwrap();
    assert_eq!(CacheLineAligned::layout(small), small);
    let large = Layout::from_size_align(CacheLineAligned::FROM_BYTES, 8).unwrap();
    let raised = CacheLineAligned::layout(large);
    assert_eq!((raised.size(), raised.align()), (large.size(), 64));
    let wider = Layout::from_size_align(4096, 4096).unwrap();
    assert_eq!(
        CacheLineAligned::layout(wider),
        wider,
        "a larger alignment is kept"
    );
}

#[test]
fn fields_start_on_a_cache_line_and_small_blocks_are_valid() {
    for n in [128usize, 200, 40_000, 1 << 20] {
        let field = vec![1.5f64; n];
        assert_eq!(offset(&field), 0, "{n} values");
        assert!(field.iter().all(|&x| x == 1.5));
        let zeroed = vec![0f32; 2 * n];
        assert_eq!(offset(&zeroed), 0, "{n} zeroed f32 values");
        assert!(zeroed.iter().all(|&x| x == 0.0));
    }
    let small: Vec<u16> = (0..7).collect();
    assert_eq!(small.as_ptr() as usize % std::mem::align_of::<u16>(), 0);
    assert_eq!(small, [0, 1, 2, 3, 4, 5, 6]);
}

#[test]
fn growing_and_shrinking_across_the_threshold_keep_the_values() {
    let mut v: Vec<u64> = Vec::new();
    for k in 0..50_000u64 {
        v.push(k * 3);
        if v.len() * 8 >= CacheLineAligned::FROM_BYTES {
            assert_eq!(offset(&v), 0, "after {} pushes", v.len());
        }
    }
    assert!(v.iter().enumerate().all(|(k, &x)| x == 3 * k as u64));
    v.truncate(10);
    v.shrink_to_fit();
    assert_eq!(v, (0..10).map(|k| 3 * k).collect::<Vec<u64>>());
    v.resize(1000, 7);
    assert_eq!(offset(&v), 0);
    assert_eq!(&v[..10], &(0..10).map(|k| 3 * k).collect::<Vec<u64>>()[..]);
    assert!(v[10..].iter().all(|&x| x == 7));
}
