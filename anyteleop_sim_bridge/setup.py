from setuptools import find_packages, setup

PACKAGE = 'anyteleop_sim_bridge'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='pybullet simulation bridge with manipulation tasks, and the real robot (ros2_control) bridge.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_bridge = anyteleop_sim_bridge.sim_node:main',
            'real_bridge = anyteleop_sim_bridge.real_node:main',
            'fake_ros2_control = anyteleop_sim_bridge.fake_controller_node:main',
        ],
    },
)
