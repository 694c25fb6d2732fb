// Shared numeric constants.
const float PI = 3.14159265358979;
const float TWO_PI = 6.28318530717959;
const float INV_PI = 0.318309886183791;
const vec3 LUMINANCE_WEIGHTS = vec3(0.2126, 0.7152, 0.0722);  // Rec.709, docs/conventions.md section 2

float luminance(vec3 c) { return dot(c, LUMINANCE_WEIGHTS); }
