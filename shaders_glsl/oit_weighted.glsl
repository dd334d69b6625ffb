#version 430 core
// Weighted blended order-independent transparency (McGuire and Bavoil 2013): the epilogue of a
// twin's fragment shader. Attachment 0 (RGBA32F, blend ONE, ONE) sums (c a w, a w), attachment 1
// (R32F, blend ZERO, ONE_MINUS_SRC_COLOR) multiplies the revealage by (1 - a). w is equation (7),
// exactly softrender.merge.weight, from the fragment's 24-bit depth as the software takes it.
#include "oit_common.glsl"

uniform float oit_near;
uniform float oit_far;

layout(location = 0) out vec4 oit_accum;
layout(location = 1) out float oit_reveal;

// alpha * clamp(10 / (1e-5 + (z / 5)^2 + (z / 200)^6), 1e-2, 3e3), z the view-space distance
float oit_weight(float z_window, float a) {
    float z_ndc = 2.0 * z_window - 1.0;
    float z = 2.0 * oit_far * oit_near / ((oit_far + oit_near) - z_ndc * (oit_far - oit_near));
    float s = z / 5.0, t = (z / 200.0) * (z / 200.0);
    return a * clamp(10.0 / (1e-5 + s * s + t * t * t), 1e-2, 3e3);
}

void main() {
    shade_main();
    uint z24 = oit_depth24(gl_FragCoord.z);
    if (z24 >= oit_opaque_depth24())
        discard;
    vec4 c = clamp(frag_color, 0.0, 1.0);
    float w = oit_weight(float(z24) / 16777215.0, c.a);
    oit_accum = vec4(c.rgb * c.a * w, c.a * w);
    oit_reveal = c.a;
}
