#version 430
// The viewer's image: exposure (stops), then the sRGB transfer function, clamped to [0, 1]
// -- the tonemap of fsgl.image_io.tonemap, so the window shows what the PNG holds.
// In split view, pixels left of the divider show left_image, the others right_image.
// The images are (H, W) with row 0 at the top, uploaded row 0 first.
// Positions come from the vertex shader, not gl_FragCoord: Mesa's llvmpipe (22.3) kept the
// window's y flip of gl_FragCoord when this program drew into a framebuffer object with
// the same uniforms, so window grabs came back upside down.

uniform sampler2D left_image;
uniform sampler2D right_image;
uniform bool split_view;
uniform float divider_px;      // divider x in framebuffer pixels
uniform float divider_width;   // drawn width of the divider line, pixels
uniform float exposure_scale;  // 2^exposure
uniform vec2 viewport;         // framebuffer size, pixels

in vec2 screen;                // (0, 0) bottom-left, (1, 1) top-right of the viewport

out vec4 color;

vec3 srgb_encode(vec3 linear) {
    vec3 c = clamp(linear, 0.0, 1.0);
    return mix(1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, 12.92 * c, lessThanEqual(c, vec3(0.0031308)));
}

void main() {
    vec2 uv = vec2(screen.x, 1.0 - screen.y);
    float x_px = screen.x * viewport.x;
    if (split_view && abs(x_px - divider_px) < 0.5 * divider_width) {
        color = vec4(1.0, 0.85, 0.2, 1.0);
        return;
    }
    vec3 hdr = (split_view && x_px >= divider_px) ? texture(right_image, uv).rgb
                                          : texture(left_image, uv).rgb;
    color = vec4(srgb_encode(hdr * exposure_scale), 1.0);
}
