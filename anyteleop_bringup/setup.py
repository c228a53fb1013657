from setuptools import find_packages, setup

PACKAGE = 'anyteleop_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', ['launch/graph.launch.py']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Bringup: the anyteleop launcher, graphs, the recorder and monitor nodes, demo export and replay.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'anyteleop = anyteleop_bringup.cli:main',
            'recorder = anyteleop_bringup.recorder_node:main',
            'sequence_publisher = anyteleop_bringup.sequence_publisher:main',
            'monitor = anyteleop_bringup.monitor_node:main',
        ],
    },
)
