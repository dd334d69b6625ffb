#version 430 core
// Depth peeling from the back (reverse depth peeling), one layer per pass: the epilogue of a twin's
// fragment shader. A fragment takes part if its 24-bit depth is strictly in front of the previous
// layer's (an R32F target the previous pass wrote; 2^24 before the first) and of the opaque depth;
// the pass's depth test (GREATER, cleared to 0) keeps the farthest of them, whose colour, depth and
// blend state are written. Ties keep the first fragment, as the software's peel_back_layer does.
#include "oit_common.glsl"

uniform sampler2D oit_prev_depth;           // R32F: the previous layer's 24-bit depth
uniform int oit_state;                      // the draw's blend state: an index into the frame's states

layout(location = 0) out vec4 oit_layer;        // the farthest fragment's colour, straight alpha
layout(location = 1) out float oit_layer_depth; // its 24-bit depth (exact in a float)
layout(location = 2) out float oit_layer_state; // and its draw's blend state (exact in a float)

void main() {
    shade_main();
    uint z = oit_depth24(gl_FragCoord.z);
    float prev = texelFetch(oit_prev_depth, ivec2(gl_FragCoord.xy), 0).r;
    if (float(z) >= prev || z >= oit_opaque_depth24())
        discard;
    oit_layer = frag_color;
    oit_layer_depth = float(z);
    oit_layer_state = float(oit_state);
}
