#version 330 core
// mesh.vert for a geometry shader to read: the same outputs, named vs_... (the geometry shader writes v_...).
in vec3 position;        // model space
in vec3 normal;          // model space
in vec3 color;

uniform mat4 mM;         // model -> world
uniform mat4 mV;         // world -> view
uniform mat4 mP;         // view -> clip
uniform mat3 mN;         // normal matrix: inverse transpose of mM's upper 3x3

out vec3 vs_position_world;
out vec3 vs_normal_world;
out vec3 vs_color;

void main() {
    vec4 world = mM * vec4(position, 1.0);
    vs_position_world = world.xyz;
    vs_normal_world = mN * normal;
    vs_color = color;
    gl_Position = mP * (mV * world);
}
