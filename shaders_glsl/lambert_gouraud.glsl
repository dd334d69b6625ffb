#version 330 core
// lambert_gouraud: lit per vertex, colour interpolated.

#include "common.glsl"

#if defined VERTEX_SHADER
out vec3 v_color;
void main() {
    vec4 world = world_position();
    gl_Position = view_proj * world;
    vec3 n = world_normal();
    v_color = clamp(unlit_color() * lambert(n, world.xyz), 0.0, 1.0);
}
#elif defined FRAGMENT_SHADER
in vec3 v_color;
out vec4 frag_color;
void main() { frag_color = clamp(vec4(v_color, alpha), 0.0, 1.0); }
#endif
