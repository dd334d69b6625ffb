#version 330 core
// cel_shading: the GLSL twin of examples/cel_shading.py (same name, same uniform names, same formulas).
// It includes the built-in shaders' uniforms and light loop from the package's shaders_glsl/.
#include "../shaders_glsl/common.glsl"

uniform float bands;
uniform float rim_width;
uniform float rim_strength;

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
    float levels = floor(bands);
    vec3 diffuse = ambient;
    for (int i = 0; i < light_count; ++i) {
        vec3 L, c;
        light_at(i, v_world, L, c);
        diffuse += c * (floor(max(dot(n, L), 0.0) * levels) / levels);
    }
    float ndv = max(dot(n, normalize(eye - v_world)), 0.0);
    float rim = (1.0 - ndv > 1.0 - rim_width) ? rim_strength : 0.0;
    frag_color = vec4(clamp(v_color * diffuse + rim, 0.0, 1.0), alpha);
}
#endif
