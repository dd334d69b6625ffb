#version 330 core
// color: unlit, base colour times vertex colour.
#include "common.glsl"

#if defined VERTEX_SHADER
out vec3 v_color;
void main() {
    gl_Position = view_proj * world_position();
    v_color = unlit_color();
}
#elif defined FRAGMENT_SHADER
in vec3 v_color;
out vec4 frag_color;
void main() { frag_color = clamp(vec4(v_color, alpha), 0.0, 1.0); }
#endif
