# flat_res_k1 with a class head (world_model.class_head, docs/models.md): each class's model also
# learns to tell its own class's pairs from the other class's after their onset (the head's
# cross-entropy at weight 1, beside the composite loss), and scores class_head, −log P(own class).
base: flat_res_k1.yaml
world_model:
  class_head: true
train:
  head_weight: 1.0
