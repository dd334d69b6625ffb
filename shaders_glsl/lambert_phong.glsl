#version 330 core
// lambert_phong: normal interpolated, lit per fragment.

#include "common.glsl"

#include "per_fragment.glsl"

#if defined FRAGMENT_SHADER
void main() {
    vec3 n = normalize(v_normal);
    frag_color = clamp(vec4(v_color * lambert(n, v_world), surface_alpha(alpha, n, v_world)), 0.0, 1.0);
}
#endif
