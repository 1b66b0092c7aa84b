#version 330 core
// mesh.vert for textured meshes: also passes the texture coordinate on.
in vec3 position;        // model space
in vec3 normal;          // model space
in vec2 uv;              // texture coordinate: (0, 0) is the texture's first texel

uniform mat4 mM;         // model -> world
uniform mat4 mV;         // world -> view
uniform mat4 mP;         // view -> clip
uniform mat3 mN;         // normal matrix: inverse transpose of mM's upper 3x3

out vec3 v_position_world;
out vec3 v_normal_world;
out vec2 v_uv;

void main() {
    vec4 world = mM * vec4(position, 1.0);
    v_position_world = world.xyz;
    v_normal_world = mN * normal;
    v_uv = uv;
    gl_Position = mP * (mV * world);
}
