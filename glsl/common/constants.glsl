// Shared numeric constants.
const float PI = 3.14159265358979;
const float TWO_PI = 6.28318530717959;
const float INV_PI = 0.318309886183791;
const vec3 LUMINANCE_WEIGHTS = vec3(LUMINANCE_R, LUMINANCE_G, LUMINANCE_B);  // fsgl/shared_constants.py

float luminance(vec3 c) { return dot(c, LUMINANCE_WEIGHTS); }
