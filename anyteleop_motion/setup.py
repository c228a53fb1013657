from setuptools import find_packages, setup

PACKAGE = 'anyteleop_motion'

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
    description='Collision-aware 120 Hz arm and hand motion generation (QP IK + Ruckig).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'motion_node = anyteleop_motion.motion_node:main',
            'joint_state_feeder = anyteleop_motion.joint_state_feeder:main',
        ],
    },
)
