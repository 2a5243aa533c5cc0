//! The `cardiomech` program's global allocator, installed in every benchmark (each
//! bench target includes this with `mod aligned;`), so that the benchmarks see the
//! fields on cache-line boundaries as the program's runs do
//! (`cardiomech::host::CacheLineAligned`; without it, glibc's `malloc` puts a 200²
//! field 16 bytes past a line and every 512-bit access of a row is split).

#[global_allocator]
static ALLOCATOR: cardiomech::host::CacheLineAligned = cardiomech::host::CacheLineAligned;
