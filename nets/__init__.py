"""Neural networks for screw-action prediction (PointNet, Flax NNX)."""
from nets.pointnet import (  # noqa: F401
    PointNetConfig, PointNetEncoder, PointNetRegressor, PointNetSegmenter, PointNetClassifier,
    TNet, build_model, classification_config, regression_config, segmentation_config,
    normalize_cloud, denormalize_axis, canonical_axis_point,
)
