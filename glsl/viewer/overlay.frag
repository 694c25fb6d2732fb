#version 430
// Overlay text: an RGBA image (sRGB colours, straight alpha), blended over the image.

uniform sampler2D text_image;

in vec2 uv;
out vec4 color;

void main() {
    color = texture(text_image, uv);
}
