#include "pipeline.h"

#include <cstddef>
#include <string>

#include "config.h"
#include "mesh_frag.spv.h"
#include "mesh_vert.spv.h"
#include "reform_comp.spv.h"
#include "skin_comp.spv.h"
#include "scene/scene.h"
#include "vk_check.h"

namespace tessera {

template <size_t N>
static VkShaderModule createShader(const Device& device, const uint32_t (&code)[N], const char* name)
{
    VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    info.codeSize = N * sizeof(uint32_t);
    info.pCode = code;
    VkShaderModule module = VK_NULL_HANDLE;
    VK_CHECK(vkCreateShaderModule(device.device, &info, nullptr, &module));
    nameObject(device, VK_OBJECT_TYPE_SHADER_MODULE, module, name);
    return module;
}

static VkPipelineLayout createPushOnlyLayout(const Device& device, VkShaderStageFlags stages, uint32_t bytes,
                                             const char* name)
{
    VkPushConstantRange push{stages, 0, bytes};
    VkPipelineLayoutCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    info.pushConstantRangeCount = 1;
    info.pPushConstantRanges = &push;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VK_CHECK(vkCreatePipelineLayout(device.device, &info, nullptr, &layout));
    nameObject(device, VK_OBJECT_TYPE_PIPELINE_LAYOUT, layout, name);
    return layout;
}

template <size_t N>
static void createComputePipeline(Pipeline& result, const Device& device, const uint32_t (&code)[N], uint32_t push_bytes,
                                  const char* name)
{
    result.layout = createPushOnlyLayout(device, VK_SHADER_STAGE_COMPUTE_BIT, push_bytes, (std::string(name) + " layout").c_str());
    VkShaderModule module = createShader(device, code, name);
    VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    info.stage.module = module;
    info.stage.pName = "main";
    info.layout = result.layout;
    VkResult r = vkCreateComputePipelines(device.device, VK_NULL_HANDLE, 1, &info, nullptr, &result.pipeline);
    vkDestroyShaderModule(device.device, module, nullptr);
    VK_CHECK(r);
    nameObject(device, VK_OBJECT_TYPE_PIPELINE, result.pipeline, name);
}

void createReformPipeline(Pipeline& result, const Device& device)
{
    createComputePipeline(result, device, kShader_reform_comp, sizeof(gpu::ReformConstants), "reform pipeline");
}

void createSkinPipeline(Pipeline& result, const Device& device)
{
    createComputePipeline(result, device, kShader_skin_comp, sizeof(gpu::SkinConstants), "skin pipeline");
}

void createMeshPipeline(Pipeline& result, const Device& device)
{
    result.layout = createPushOnlyLayout(device, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
                                         sizeof(gpu::FrameConstants), "mesh pipeline layout");

    VkShaderModule vert = createShader(device, kShader_mesh_vert, "mesh.vert");
    VkShaderModule frag = createShader(device, kShader_mesh_frag, "mesh.frag");
    VkPipelineShaderStageCreateInfo stages[2] = {{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
                                                 {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
    stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
    stages[0].module = vert;
    stages[0].pName = "main";
    stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
    stages[1].module = frag;
    stages[1].pName = "main";

    VkVertexInputBindingDescription binding{TESSERA_VERTEX_BINDING, sizeof(Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
    VkVertexInputAttributeDescription attributes[2] = {
        {0, TESSERA_VERTEX_BINDING, VK_FORMAT_R32G32B32_SFLOAT, uint32_t(offsetof(Vertex, position))},
        {1, TESSERA_VERTEX_BINDING, VK_FORMAT_R32G32B32_SFLOAT, uint32_t(offsetof(Vertex, normal))},
    };
    VkPipelineVertexInputStateCreateInfo vertex_input{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    vertex_input.vertexBindingDescriptionCount = 1;
    vertex_input.pVertexBindingDescriptions = &binding;
    vertex_input.vertexAttributeDescriptionCount = 2;
    vertex_input.pVertexAttributeDescriptions = attributes;

    VkPipelineInputAssemblyStateCreateInfo assembly{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
    assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
    VkPipelineViewportStateCreateInfo viewport{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
    viewport.viewportCount = 1;
    viewport.scissorCount = 1;
    VkPipelineRasterizationStateCreateInfo raster{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
    raster.polygonMode = VK_POLYGON_MODE_FILL;
    raster.cullMode = VK_CULL_MODE_NONE;  // CAD surfaces are open and seen from both sides
    raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
    raster.lineWidth = 1.0f;
    VkPipelineMultisampleStateCreateInfo multisample{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
    multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
    VkPipelineDepthStencilStateCreateInfo depth{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
    depth.depthTestEnable = VK_TRUE;
    depth.depthWriteEnable = VK_TRUE;
    depth.depthCompareOp = VK_COMPARE_OP_GREATER;  // reversed-Z
    VkPipelineColorBlendAttachmentState blend_attachment{};
    blend_attachment.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT |
                                      VK_COLOR_COMPONENT_A_BIT;
    VkPipelineColorBlendStateCreateInfo blend{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    blend.attachmentCount = 1;
    blend.pAttachments = &blend_attachment;
    VkDynamicState dynamic_states[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
    dynamic.dynamicStateCount = 2;
    dynamic.pDynamicStates = dynamic_states;

    VkFormat color_format = kColorFormat;
    VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
    rendering.colorAttachmentCount = 1;
    rendering.pColorAttachmentFormats = &color_format;
    rendering.depthAttachmentFormat = kDepthFormat;

    VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
    info.pNext = &rendering;
    info.stageCount = 2;
    info.pStages = stages;
    info.pVertexInputState = &vertex_input;
    info.pInputAssemblyState = &assembly;
    info.pViewportState = &viewport;
    info.pRasterizationState = &raster;
    info.pMultisampleState = &multisample;
    info.pDepthStencilState = &depth;
    info.pColorBlendState = &blend;
    info.pDynamicState = &dynamic;
    info.layout = result.layout;
    VkResult r = vkCreateGraphicsPipelines(device.device, VK_NULL_HANDLE, 1, &info, nullptr, &result.pipeline);
    vkDestroyShaderModule(device.device, vert, nullptr);
    vkDestroyShaderModule(device.device, frag, nullptr);
    VK_CHECK(r);
    nameObject(device, VK_OBJECT_TYPE_PIPELINE, result.pipeline, "mesh pipeline");
}

void destroyPipeline(Pipeline& pipeline, const Device& device)
{
    if (pipeline.pipeline) vkDestroyPipeline(device.device, pipeline.pipeline, nullptr);
    if (pipeline.layout) vkDestroyPipelineLayout(device.device, pipeline.layout, nullptr);
    pipeline = Pipeline{};
}

}  // namespace tessera
