"""ROS 2 launch file for a full ROS install or the docker image.

    ros2 launch anyteleop_bringup graph.launch.py graph:=<graph.yaml> [args:="name:=value name2:=value2"]

Reads the same graph YAML as ``anyteleop launch`` (anyteleop_bringup.graph) and
starts the same nodes with the same names, namespaces, parameters and remappings, each with its
``nice`` and ``cpus`` (a ``nice`` / ``taskset`` prefix). Containers are not composed here: each node of
a container runs in its own process, with the same topics.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from anyteleop_bringup.graph import load_graph


def _nodes(context):
    overrides = dict(item.split(':=', 1) for item in LaunchConfiguration('args').perform(context).split() if item)
    graph = load_graph(LaunchConfiguration('graph').perform(context), overrides)
    actions = []
    for spec in graph.nodes:
        actions.append(Node(
            package=spec.package, executable=spec.executable, name=spec.name, namespace=spec.namespace,
            parameters=[str(f) for f in spec.params_files] + ([spec.parameters] if spec.parameters else []),
            remappings=list(spec.remappings.items()), arguments=spec.arguments,
            additional_env=spec.env, respawn=spec.respawn, respawn_delay=spec.respawn_delay,
            on_exit=Shutdown() if spec.shutdown_on_exit else None, output='screen',
            prefix=' '.join(spec.command_prefix()) or None))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('graph', description='graph YAML file (config/graphs/*.yaml)'),
        DeclareLaunchArgument('args', default_value='', description='graph args as "name:=value ..."'),
        OpaqueFunction(function=_nodes),
    ])
