from setuptools import find_packages, setup

package_name = 'boom_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Boom roll-control maintainers',
    maintainer_email='maintainers@example.com',
    description=(
        'Recording (rosbag2 via rosbags), replay and replay comparison, analysis reports '
        '(boom-report) and the live rerun view of the boom graph.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = boom_tools.recorder_node:main',
            'replay = boom_tools.replay_node:main',
            'rerun_view = boom_tools.rerun_view_node:main',
            'boom-report = boom_tools.report_cli:main',
        ],
    },
)
