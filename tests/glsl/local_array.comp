#version 430
// Benchmark kernel for tools/bench_local_arrays.py: does llvmpipe keep a local array that a
// loop counter indexes in registers, or store and load it lane by lane? Each invocation
// runs ROUNDS x 64 steps of one of three bodies:
//   VARIANT 0: one sin a step, no array (the arithmetic alone);
//   VARIANT 1: two sins a step, no array;
//   VARIANT 2: one sin a step written to float a[64], then a[i] * a[63 - i] read back:
//              variant 0's arithmetic plus one store and two loads a step.
layout(local_size_x = 64) in;

layout(std430, binding = BINDING_FREE_0) writeonly buffer Sums { float sums[]; };
uniform int rounds;

void main() {
    float x = float(gl_GlobalInvocationID.x) * 1e-3;
    float total = 0.0;
    for (int r = 0; r < rounds; ++r) {
#if VARIANT == 2
        float a[64];
        for (int i = 0; i < 64; ++i) a[i] = sin(x + float(i));
        for (int i = 0; i < 64; ++i) total += a[i] * a[63 - i];
#else
        for (int i = 0; i < 64; ++i) {
            float v = sin(x + float(i));
#if VARIANT == 1
            total += v * sin(x + float(63 - i));
#else
            total += v * v;
#endif
        }
#endif
        x += 1.0;
    }
    sums[gl_GlobalInvocationID.x] = total;
}
