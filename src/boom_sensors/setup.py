from setuptools import find_packages, setup

package_name = 'boom_sensors'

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
        'Height-sensor processing for the spray boom: per-sensor filtering, '
        'outlier rejection and boom roll estimation relative to the target '
        'surface.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'roll_estimator = boom_sensors.roll_estimator_node:main',
            'height_sensor = boom_sensors.height_sensor_node:main',
            'cylinder_sensor = boom_sensors.cylinder_sensor_node:main',
        ],
    },
)
