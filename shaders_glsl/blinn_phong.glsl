#version 330 core
// blinn_phong: normal interpolated, lit per fragment.
#define BLINN
#include "common.glsl"

#include "per_fragment.glsl"

#if defined FRAGMENT_SHADER
void main() {
    vec3 n = normalize(v_normal);
    vec3 diffuse, spec;
    blinn(n, v_world, diffuse, spec);
    frag_color = clamp(vec4(v_color * diffuse + spec, surface_alpha(alpha, n, v_world)), 0.0, 1.0);
}
#endif
