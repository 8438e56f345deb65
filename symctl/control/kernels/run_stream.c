/* symctl's run streams in C99 (symctl.streams.RunStreams, for exported controllers that draw):
 * run r of family (f_1 .. f_k) and seed s is numpy's
 *     Generator(PCG64(SeedSequence(s, spawn_key=(f_1, .., f_k, r))))
 * and its uniform doubles are Generator.random()'s: (next_uint64 >> 11) * 2^-53.  Written from
 * numpy's algorithms (SeedSequence's hash mixing, pool of four 32-bit words; PCG64's 128-bit LCG
 * with the XSL-RR output), with 128-bit arithmetic on two 64-bit halves (C99 has no __int128).
 * Only the uniform stream is served: a RunStreams that also draws normals interleaves them in
 * blocks of 4096 from the same generator. */

typedef unsigned long long sym_u64;
typedef unsigned int sym_u32;

typedef struct { sym_u64 hi, lo; } sym_u128;
typedef struct { sym_u128 state, inc; } sym_stream;

#define SYM_POOL 4
#define SYM_MAX_WORDS 64

static sym_u32 sym_hashmix(sym_u32 value, sym_u32* hash_const) {
  value ^= *hash_const;
  *hash_const *= 0x931e8875u;
  value *= *hash_const;
  value ^= value >> 16;
  return value;
}

static sym_u32 sym_mix(sym_u32 x, sym_u32 y) {
  sym_u32 r = 0xca01f9ddu * x - 0x4973f715u * y;
  r ^= r >> 16;
  return r;
}

/* an integer as numpy's _coerce_to_uint32_array: little-endian 32-bit words, at least one */
static int sym_words(sym_u64 v, sym_u32* out) {
  int n = 0;
  do {
    out[n++] = (sym_u32) (v & 0xffffffffu);
    v >>= 32;
  } while (v);
  return n;
}

static void sym_seed_pool(sym_u64 seed, const sym_u64* key, int nkey, sym_u32* pool) {
  sym_u32 entropy[SYM_MAX_WORDS];
  sym_u32 hash_const = 0x43b0d7e5u;
  int n = sym_words(seed, entropy), i, j, k;
  if (nkey > 0)
    while (n < SYM_POOL) entropy[n++] = 0; /* the run entropy padded to the pool when a spawn key follows */
  for (k = 0; k < nkey; ++k) n += sym_words(key[k], entropy + n);
  for (i = 0; i < SYM_POOL; ++i) pool[i] = sym_hashmix(i < n ? entropy[i] : 0u, &hash_const);
  for (i = 0; i < SYM_POOL; ++i)
    for (j = 0; j < SYM_POOL; ++j)
      if (i != j) pool[j] = sym_mix(pool[j], sym_hashmix(pool[i], &hash_const));
  for (i = SYM_POOL; i < n; ++i)
    for (j = 0; j < SYM_POOL; ++j) pool[j] = sym_mix(pool[j], sym_hashmix(entropy[i], &hash_const));
}

/* SeedSequence.generate_state(4, uint64): eight words from the pool, paired little-endian */
static void sym_generate_state(const sym_u32* pool, sym_u64* out) {
  sym_u32 hash_const = 0x8b51f9ddu, w[8];
  int i;
  for (i = 0; i < 8; ++i) {
    sym_u32 v = pool[i % SYM_POOL];
    v ^= hash_const;
    hash_const *= 0x58f38dedu;
    v *= hash_const;
    v ^= v >> 16;
    w[i] = v;
  }
  for (i = 0; i < 4; ++i) out[i] = (sym_u64) w[2 * i] | ((sym_u64) w[2 * i + 1] << 32);
}

static sym_u128 sym_add(sym_u128 a, sym_u128 b) {
  sym_u128 r;
  r.lo = a.lo + b.lo;
  r.hi = a.hi + b.hi + (r.lo < a.lo);
  return r;
}

/* the full 128-bit product of two 64-bit words */
static sym_u128 sym_mul64(sym_u64 a, sym_u64 b) {
  const sym_u64 a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
  const sym_u64 p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
  const sym_u64 mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
  sym_u128 r;
  r.lo = (mid << 32) | (p00 & 0xffffffffu);
  r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
  return r;
}

static sym_u128 sym_mul(sym_u128 a, sym_u128 b) { /* mod 2^128 */
  sym_u128 r = sym_mul64(a.lo, b.lo);
  r.hi += a.hi * b.lo + a.lo * b.hi;
  return r;
}

static void sym_step(sym_stream* s) {
  static const sym_u128 mult = {0x2360ed051fc65da4ull, 0x4385df649fccf645ull};
  s->state = sym_add(sym_mul(s->state, mult), s->inc);
}

/* run ``run`` of family key[0..nkey-1] (the spawn key's leading entries) and ``seed`` */
static void sym_stream_seed(sym_stream* s, sym_u64 seed, const sym_u64* family, int nfamily, sym_u64 run) {
  sym_u64 key[SYM_MAX_WORDS / 2], st[4];
  sym_u32 pool[SYM_POOL];
  int k;
  for (k = 0; k < nfamily; ++k) key[k] = family[k];
  key[nfamily] = run;
  sym_seed_pool(seed, key, nfamily + 1, pool);
  sym_generate_state(pool, st);
  /* pcg64_set_seed(seed = (st[0] << 64 | st[1]), inc = (st[2] << 64 | st[3])): srandom */
  s->inc.hi = (st[2] << 1) | (st[3] >> 63);
  s->inc.lo = (st[3] << 1) | 1u;
  s->state.hi = 0;
  s->state.lo = 0;
  sym_step(s);
  s->state = sym_add(s->state, (sym_u128){st[0], st[1]});
  sym_step(s);
}

static sym_u64 sym_next64(sym_stream* s) {
  unsigned rot;
  sym_u64 x;
  sym_step(s);
  rot = (unsigned) (s->state.hi >> 58);
  x = s->state.hi ^ s->state.lo;
  return rot ? (x >> rot) | (x << (64u - rot)) : x;
}

/* Generator.random(): a uniform double in [0, 1) */
static double sym_uniform(sym_stream* s) { return (double) (sym_next64(s) >> 11) * (1.0 / 9007199254740992.0); }
