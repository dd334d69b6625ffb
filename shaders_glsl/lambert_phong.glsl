#version 330 core
// lambert_phong: normal interpolated, lit per fragment.

#include "common.glsl"

#if defined VERTEX_SHADER
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
void main() {
    vec4 world = world_position();
    gl_Position = view_proj * world;
    v_world = world.xyz;
    v_normal = world_normal();
    v_color = unlit_color();
}
#elif defined FRAGMENT_SHADER
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
out vec4 frag_color;
void main() {
    vec3 n = normalize(v_normal);
    frag_color = clamp(vec4(v_color * lambert(n, v_world), surface_alpha(alpha, n, v_world)), 0.0, 1.0);
}
#endif
