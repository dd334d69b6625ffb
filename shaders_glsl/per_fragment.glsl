// The vertex stage and varyings of the shaders lit per fragment (the twin of softrender.shading._Phong):
// world position, world normal and unlit colour, interpolated; the including file writes the fragment main().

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
#endif
