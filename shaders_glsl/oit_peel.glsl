#version 430 core
// Depth peeling (Everitt 2001), one layer per pass: the epilogue of a twin's fragment shader.
// A fragment takes part if its 24-bit depth is strictly behind the previous layer's and strictly
// in front of the opaque depth; the pass's depth test (LESS) keeps the nearest of them, whose
// colour and depth are written. Ties keep the first fragment, as the software's peel_layer does.
#include "oit_common.glsl"

uniform sampler2D oit_prev_depth;           // R32F: the previous layer's 24-bit depth, -1 before the first

layout(location = 0) out vec4 oit_layer;        // the nearest fragment's colour, straight alpha
layout(location = 1) out float oit_layer_depth; // and its 24-bit depth (exact in a float)

void main() {
    shade_main();
    uint z = oit_depth24(gl_FragCoord.z);
    float prev = texelFetch(oit_prev_depth, ivec2(gl_FragCoord.xy), 0).r;
    if (float(z) <= prev || z >= oit_opaque_depth24())
        discard;
    oit_layer = clamp(frag_color, 0.0, 1.0);
    oit_layer_depth = float(z);
}
