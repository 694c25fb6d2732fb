#version 430
// The four peeled distance layers into the channels of one RGBA32F atlas.
uniform sampler2D layer0, layer1, layer2, layer3;
out vec4 layers;

void main() {
    ivec2 texel = ivec2(gl_FragCoord.xy);
    layers = vec4(texelFetch(layer0, texel, 0).r, texelFetch(layer1, texel, 0).r,
                  texelFetch(layer2, texel, 0).r, texelFetch(layer3, texel, 0).r);
}
