#version 430
// Test kernel for tests/regression.py's builtin_fingerprint: the GLSL built-in functions
// whose last bits depend on how the driver evaluates them (llvmpipe's polynomials with or
// without fused multiply-adds), on FINGERPRINT_INPUTS fixed arguments in [0, 1).
layout(local_size_x = 64) in;

layout(std430, binding = BINDING_FREE_0) writeonly buffer Results { float results[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    float x = (float(i) + 0.5) / float(FINGERPRINT_INPUTS);
    uint o = 6u * i;
    results[o] = sin(10.0 * x);
    results[o + 1u] = cos(10.0 * x);
    results[o + 2u] = exp(4.0 * x - 2.0);
    results[o + 3u] = log(x);
    results[o + 4u] = pow(x, 2.2);
    results[o + 5u] = atan(x - 0.5, x + 0.1);
}
