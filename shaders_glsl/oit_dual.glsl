#version 430 core
// Dual depth peeling (Bavoil and Myers 2008): the epilogue of a twin's fragment shader.
// Each pass peels the nearest and the farthest layer left at once. Attachment 0 (RG32F, MAX
// blending) finds the depth range (-near, far) of what is left for the next pass; attachment 1
// accumulates the near layers front to back (under: ONE_MINUS_DST_ALPHA, ONE), attachment 2 the
// far layers back to front (over: ONE, ONE_MINUS_SRC_ALPHA), both premultiplied. Depths are the
// 24-bit integers of the depth buffer, exact in a float, so equal means equal.
#include "oit_common.glsl"

#define OIT_NONE -1.0e9                      // the cleared range: nothing left

uniform sampler2D oit_prev_range;            // RG32F: (-near, far) left after the previous pass
uniform int oit_init;                        // 1: the first pass, which only finds the range

layout(location = 0) out vec2 oit_range;
layout(location = 1) out vec4 oit_front;
layout(location = 2) out vec4 oit_back;

void main() {
    shade_main();
    uint z24 = oit_depth24(gl_FragCoord.z);
    if (z24 >= oit_opaque_depth24())
        discard;
    float z = float(z24);
    oit_front = vec4(0.0);                   // neutral under both blend functions
    oit_back = vec4(0.0);
    if (oit_init != 0) {
        oit_range = vec2(-z, z);
        return;
    }
    vec2 range = texelFetch(oit_prev_range, ivec2(gl_FragCoord.xy), 0).rg;
    float near = -range.x, far = range.y;
    if (z < near || z > far)
        discard;                             // peeled by an earlier pass (the occlusion query skips it)
    if (z > near && z < far) {
        oit_range = vec2(-z, z);             // still to peel
        return;
    }
    oit_range = vec2(OIT_NONE);
    vec4 c = clamp(frag_color, 0.0, 1.0);
    vec4 premultiplied = vec4(c.rgb * c.a, c.a);
    if (z == near)
        oit_front = premultiplied;
    else
        oit_back = premultiplied;
}
